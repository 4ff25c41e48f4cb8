// Cranio's workstation page: sign in, pick or upload a model, plan on the skull, register,
// run a session and watch it live. Every control goes through the REST API; the role of the
// token decides which controls are enabled.
import './style.css';
import { api, ApiError, getToken, setToken } from './api.js';
import { Viewer } from './viewer.js';
import { LiveView, setVocabulary } from './live.js';
import { SliceViews } from './slices.js';
import uPlot from 'uplot';

const $ = (id) => document.getElementById(id);
const ROLES = ['viewer', 'planner', 'operator', 'admin'];
let role = null, modelId = null, planId = null, regId = null, session = null, T_model_base = null;

const viewer = new Viewer($('scene'));
const slices = new SliceViews($('slices'));
const live = new LiveView(
  { force: $('chart-force'), sound: $('chart-sound'), belief: $('chart-belief'), raw: $('chart-raw'), timeline: $('timeline') },
  {
    banner, state: showState, event: logEvent, end: showEnd,
    frame: (f) => {
      $('xi').textContent = f.xi.toFixed(2);
      $('feed').textContent = f.feed_mm_s.toFixed(1);
      if (T_model_base) {
        const tip = apply(T_model_base, f.tcp);
        viewer.setTool(tip);
        slices.setTool(tip);
      }
    },
  });

function banner(text) {
  $('banner').hidden = !text;
  $('banner').textContent = text || '';
}

function dl(el, rows) {
  el.replaceChildren(...Object.entries(rows).flatMap(([k, v]) => {
    const dt = document.createElement('dt'); dt.textContent = k;
    const dd = document.createElement('dd'); dd.textContent = v;
    return [dt, dd];
  }));
}

const fmt = (x, d = 2) => (typeof x === 'number' ? x.toFixed(d) : String(x));
const vec = (text) => text.split(',').map((s) => Number(s.trim()));

// 4x4 rows → apply to [x, y, z, …]; and the inverse of a rigid transform.
function apply(M, p) {
  return [0, 1, 2].map((r) => M[r][0] * p[0] + M[r][1] * p[1] + M[r][2] * p[2] + M[r][3]);
}
function invert(M) {
  const R = [0, 1, 2].map((r) => [0, 1, 2].map((c) => M[c][r]));
  const t = [0, 1, 2].map((r) => -(R[r][0] * M[0][3] + R[r][1] * M[1][3] + R[r][2] * M[2][3]));
  return [[...R[0], t[0]], [...R[1], t[1]], [...R[2], t[2]], [0, 0, 0, 1]];
}

function allowed(need) { return role && ROLES.indexOf(role) >= ROLES.indexOf(need); }
function enableByRole() {
  for (const [id, need] of [['plan-btn', 'planner'], ['file', 'planner'], ['reg-btn', 'operator'],
    ['create-btn', 'operator']]) $(id).disabled = !allowed(need);
  $('estop').disabled = !role;
}

async function showServer() {
  try {
    const s = await api('GET', '/api/v1/system');
    setVocabulary(s.vocabulary);
    $('server').textContent = `${s.name} ${s.version} · API v${s.api_version}`;
  } catch (e) { $('server').textContent = `server unreachable: ${e.message}`; }
}

async function signIn(token) {
  setToken(token);
  try {
    const me = await api('GET', '/api/v1/me');
    role = me.role;
    $('whoami').textContent = `${me.name} (${me.role})`;
    enableByRole();
    await loadModels();
    await loadHistory();
  } catch (e) {
    role = null;
    $('whoami').textContent = `sign-in failed: ${e.message}`;
    enableByRole();
  }
}

async function loadModels(select) {
  const { items } = await api('GET', '/api/v1/models');
  $('model').replaceChildren(...items.map((m) => {
    const o = document.createElement('option'); o.value = m.id; o.textContent = `${m.id} · ${m.name}`; return o;
  }));
  if (items.length) await selectModel(select || items[0].id);
}

async function selectModel(id) {
  // A plan and a registration belong to their model: another model starts without them.
  if (modelId !== Number(id)) { planId = null; regId = null; }
  modelId = Number(id);
  $('model').value = String(id);
  const chosen = modelId;
  const m = await api('GET', `/api/v1/models/${id}`);
  if (modelId !== chosen) return;  // another model was chosen meanwhile
  dl($('model-stats'), {
    kind: m.kind, triangles: m.stats.triangles, 'extent (mm)': m.stats.extent_mm.map((x) => fmt(x, 0)).join(' × '),
    'open edges': m.stats.open_edges, components: m.stats.components,
  });
  const stl = await api('GET', `/api/v1/models/${id}/mesh`);
  if (modelId !== chosen) return;
  viewer.setMesh(stl);
  thicknessFor = null;
  await slices.setModel(m);
  showThickness().catch((e) => banner(`thickness: ${e.message}`));  // seconds for a CT's mesh
}

// The colour map is fetched once per model, when first asked for (seconds for a CT's mesh).
let thicknessFor = null;
async function showThickness() {
  const on = $('thickness').checked;
  $('thickness-legend').hidden = !on;
  if (on && thicknessFor !== modelId) {
    const id = modelId;
    const values = new Float32Array(await api('GET', `/api/v1/models/${id}/thickness`));
    if (id !== modelId) return;  // another model was chosen meanwhile
    viewer.setThickness(values);
    thicknessFor = id;
  }
  viewer.showThickness(on);
}

async function upload(file) {
  try {
    const buf = await file.arrayBuffer();
    const m = await api('POST', `/api/v1/models?name=${encodeURIComponent(file.name)}`, buf, 'application/octet-stream');
    await loadModels(m.id);
  } catch (e) { $('plan-error').textContent = `upload: ${e.message}`; }
}

viewer.onPick = (p, n) => {
  if ($('lm-pick').checked) { addLandmark([p.x, p.y, p.z]); return; }
  $('center').value = [p.x, p.y, p.z].map((x) => fmt(x, 2)).join(', ');
  $('axis').value = [n.x, n.y, n.z].map((x) => fmt(x, 3)).join(', ');
};

// Landmark pairs for registration: the model side picked on the skull, the camera side typed
// (what a tracked pointer or the camera's own picking gives).
function addLandmark(model) {
  const body = document.querySelector('#landmarks tbody');
  const row = document.createElement('tr');
  row.dataset.model = JSON.stringify(model);
  const n = body.children.length + 1;
  row.innerHTML = `<td>${n}</td><td>${model.map((x) => fmt(x, 1)).join(', ')}</td>` +
    `<td><input class="lm-camera" placeholder="x, y, z" aria-label="landmark ${n} in the camera frame, mm"></td>` +
    '<td><button type="button" class="lm-del" aria-label="remove">×</button></td>';
  row.querySelector('.lm-del').addEventListener('click', () => { row.remove(); viewer.setLandmarks(landmarkModels()); });
  body.appendChild(row);
  viewer.setLandmarks(landmarkModels());
}
function landmarkModels() {
  return [...document.querySelectorAll('#landmarks tbody tr')].map((r) => JSON.parse(r.dataset.model));
}
function landmarkPairs() {
  const pairs = [];
  for (const [i, r] of [...document.querySelectorAll('#landmarks tbody tr')].entries()) {
    const input = r.querySelector('.lm-camera');
    input.classList.remove('bad');
    const c = input.value.split(',').map((x) => Number(x.trim()));
    if (c.length !== 3 || c.some((x) => !Number.isFinite(x))) {
      input.classList.add('bad');
      throw new Error(`landmark ${i + 1}: type its camera position as x, y, z in mm`);
    }
    pairs.push({ camera_mm: c, model_mm: JSON.parse(r.dataset.model) });
  }
  if (pairs.length < 3) throw new Error(`${pairs.length} landmark(s): at least 3 are needed`);
  return pairs;
}

async function plan(ev) {
  ev.preventDefault();
  for (const el of document.querySelectorAll('#plan-form input')) el.classList.remove('bad');
  $('plan-error').textContent = '';
  const body = {
    model_id: modelId, center_mm: vec($('center').value), radius_mm: Number($('radius').value),
    depth_per_turn_mm: Number($('pitch').value), tilt_deg: Number($('tilt').value),
  };
  if ($('axis').value.trim()) body.axis = vec($('axis').value); else body.use_outer_normal = true;
  try {
    const p = await api('POST', '/api/v1/plans', body);
    planId = p.id;
    const full = await api('GET', `/api/v1/plans/${p.id}`);
    viewer.setPlan(full);
    await slices.setPlan(full);
    const s = p.summary;
    dl($('plan-stats'), {
      plan: p.id, turns: s.n_turns, 'ΔH (mm)': fmt(s.delta_h_mm), 'thickness (mm)': `${fmt(s.thickness_min_mm)}–${fmt(s.thickness_max_mm)}`,
      'T_main (mm)': fmt(s.main_length_mm, 0), 'expected (s)': fmt(s.expected_time_s, 0),
    });
    drawThickness(full.result.thickness.values_mm);
    // Downloads go through fetch: the API wants the token in a header, which a plain link lacks.
    $('plan-links').replaceChildren(
      downloadLink('T_main CSV', p.main_csv_href, `plan-${p.id}-main.csv`), ' · ',
      downloadLink('T_aux CSV', p.aux_csv_href, `plan-${p.id}-aux.csv`), ' · ',
      downloadLink('plan JSON', p.href, `plan-${p.id}.json`));
  } catch (e) {
    $('plan-error').textContent = e.message;
    if (e instanceof ApiError && e.field) {
      const el = document.querySelector(`#plan-form [data-field="${e.field}"]`);
      if (el) { el.classList.add('bad'); el.focus(); }
    }
  }
}

function downloadLink(label, href, filename) {
  const a = document.createElement('a');
  a.href = '#';
  a.textContent = label;
  a.addEventListener('click', async (ev) => {
    ev.preventDefault();
    const res = await fetch(href, { headers: { Authorization: `Bearer ${getToken()}` } });
    const url = URL.createObjectURL(await res.blob());
    const tmp = document.createElement('a');
    tmp.href = url; tmp.download = filename; tmp.click();
    setTimeout(() => URL.revokeObjectURL(url), 1000);
  });
  return a;
}

let thicknessChart = null;
function drawThickness(values) {
  const phi = values.map((_, i) => (360 * i) / values.length);
  if (thicknessChart) thicknessChart.destroy();
  thicknessChart = new uPlot({
    title: 'bone thickness along the contour (mm)', width: $('chart-thickness').clientWidth || 290, height: 130,
    scales: { x: { time: false } }, series: [{ label: 'φ (°)' }, { label: 'thickness', stroke: '#e8dcc0' }],
    axes: [{ stroke: '#aaa' }, { stroke: '#aaa' }],
  }, [phi, values], $('chart-thickness'));
  $('chart-thickness').dataset.samples = String(values.length);
}

async function register() {
  $('reg-result').textContent = '';
  try {
    const cloud = $('cloud').files[0], cam = $('camera').files[0];
    if (!cloud || !cam) throw new Error('choose a cloud and its camera JSON');
    const camera = JSON.parse(await cam.text());
    const useLandmarks = $('lm-use').checked;
    const start = useLandmarks ? { landmarks: landmarkPairs() }
      : { initial_T_camera_model: camera.initial_T_camera_model };
    const blob = await api('POST', '/api/v1/blobs', await cloud.arrayBuffer(), 'application/octet-stream');
    const r = await api('POST', '/api/v1/registrations', {
      model_id: modelId, cloud_hash: blob.hash, unit: camera.unit || 'm', T_base_camera: camera.T_base_camera,
      ...start, ...(planId ? { plan_id: planId } : {}),
    });
    regId = r.id;
    // The cloud over the model: where the initial guess put it, and where registration did.
    const bytes = await cloud.arrayBuffer();
    const scale = (camera.unit || 'm') === 'm' ? 1000 : 1;
    if (useLandmarks) viewer.removeCloud('before');  // no guess to show
    else viewer.setCloud('before', bytes, scale, invert(camera.initial_T_camera_model));
    viewer.setCloud('after', bytes, scale, invert(r.T_camera_model));
    viewer.showCloud('before', $('show-before').checked);
    const lm = r.landmark_rmse_mm == null ? '' : `, landmarks RMSE ${fmt(r.landmark_rmse_mm)} mm`;
    $('reg-result').textContent = `registration ${r.id} (from ${r.coarse_method}${lm}): fitness ${fmt(r.fitness, 3)}, RMSE ${fmt(r.rmse_mm)} mm, TRE ≈ ${fmt(r.tre_mm)} mm${r.acceptable ? '' : ' — NOT acceptable: ' + r.warnings.join('; ')}`;
  } catch (e) { $('reg-result').textContent = e.message; }
}

function setSessionButtons(state) {
  const live = ['armed', 'running', 'paused', 'breakthrough', 'residual', 'retracting'].includes(state);
  const op = allowed('operator');
  $('start-btn').disabled = !(op && state === 'armed');
  $('pause-btn').disabled = !(op && ['running', 'breakthrough', 'residual'].includes(state));
  $('resume-btn').disabled = !(op && state === 'paused');
  $('abort-btn').disabled = !(op && live);
  $('ack-btn').disabled = !(op && state === 'fault');
  $('create-btn').disabled = !(op && !live);
}

// A command's reply can arrive after the live feed already said the session ended (an abort
// answers "running": the loop stops at its next cycle): an ended session never shows live again.
const ENDED = ['done', 'aborted', 'fault'];
let shown = { id: null, state: null };
function showState(state, record) {
  if (shown.id === session && ENDED.includes(shown.state) && !ENDED.includes(state)) return;
  shown = { id: session, state };
  $('state').textContent = state;
  document.body.dataset.sessionState = state;
  setSessionButtons(state);
  if (record && record.config && record.config.T_base_model) T_model_base = invert(record.config.T_base_model);
}

function logEvent(e) {
  if (e.type === 'layer') return;
  const li = document.createElement('li');
  li.className = `ev ev-${e.type}`;
  li.textContent = `${fmt(e.time_s)} s · ${e.type}${e.details && Object.keys(e.details).length ? ' · ' + JSON.stringify(e.details).slice(0, 120) : ''}`;
  $('events').prepend(li);
}

function showEnd(record) {
  const t = record.truth || {};
  dl($('truth'), record.truth ? {
    outcome: record.state, 'flap free': t.flap_free, 'dural injury': t.dural_injury,
    'residual (mm)': fmt(t.residual_mean_mm), 'overshoot (mm)': fmt(t.overshoot_mm), 'time (s)': fmt(t.time_s, 1),
  } : { outcome: record.state, reason: record.reason });
  document.body.dataset.truth = record.truth ? (t.flap_free && !t.dural_injury ? 'ok' : 'bad') : 'none';
  loadHistory();
}

async function sessionCommand(what) {
  $('session-error').textContent = '';
  try {
    const s = await api('POST', `/api/v1/sessions/${session}/${what}`);
    showState(s.state, s);
  } catch (e) { $('session-error').textContent = e.message; }
}

async function createSession() {
  $('session-error').textContent = '';
  if (!planId) { $('session-error').textContent = 'plan a window first'; return; }
  try {
    const s = await api('POST', '/api/v1/sessions', {
      plan_id: planId, executor: $('executor').value, speed: Number($('speed').value),
      ...(regId ? { registration_id: regId } : {}),
    });
    session = s.id;
    $('events').replaceChildren();
    $('truth').replaceChildren();
    delete document.body.dataset.truth;
    live.reset();
    showState(s.state, s);
    live.connect(s.id);
  } catch (e) { $('session-error').textContent = e.message; }
}

// The server answers the e-stop ahead of all other work; a lost connection is retried at once.
async function estop() {
  let last;
  for (let attempt = 0; attempt < 3; ++attempt) {
    try {
      const r = await api('POST', '/api/v1/estop');
      banner(`E-STOP: ${r.stopped.length} session(s) stopped`);
      return;
    } catch (e) {
      last = e;
      if (e.status && e.status < 500) break;  // refused (a bad token): retrying will not help
    }
  }
  banner(`E-STOP failed: ${last.message}`);
}

async function loadHistory() {
  try {
    const { items } = await api('GET', '/api/v1/sessions?limit=20');
    $('history').querySelector('tbody').replaceChildren(...items.map((s) => {
      const tr = document.createElement('tr');
      const t = s.truth || {};
      for (const v of [s.id, s.state, (s.config && s.config.executor) || 'projection',
        t.flap_free === undefined ? '–' : t.flap_free, t.residual_mean_mm === undefined ? '–' : fmt(t.residual_mean_mm)]) {
        const td = document.createElement('td'); td.textContent = v; tr.append(td);
      }
      const td = document.createElement('td');
      const b = document.createElement('button');
      b.textContent = s.has_recording ? 'replay' : 'view'; b.type = 'button';
      b.className = 'history-open';
      b.dataset.session = String(s.id);
      b.onclick = () => {
        session = s.id; live.reset(); $('events').replaceChildren(); $('truth').replaceChildren();
        live.connect(s.id, s.has_recording, Number($('speed').value) || 20);
      };
      td.append(b); tr.append(td);
      return tr;
    }));
  } catch { /* signed out */ }
}

$('login').addEventListener('submit', (ev) => { ev.preventDefault(); signIn($('token').value.trim()); });
$('model').addEventListener('change', () => selectModel($('model').value));
$('file').addEventListener('change', () => $('file').files[0] && upload($('file').files[0]));
$('drop').addEventListener('dragover', (ev) => ev.preventDefault());
$('drop').addEventListener('drop', (ev) => { ev.preventDefault(); if (ev.dataTransfer.files[0]) upload(ev.dataTransfer.files[0]); });
$('plan-form').addEventListener('submit', plan);
$('reg-btn').addEventListener('click', register);
$('create-btn').addEventListener('click', createSession);
for (const w of ['start', 'pause', 'resume', 'abort']) $(`${w}-btn`).addEventListener('click', () => sessionCommand(w));
$('ack-btn').addEventListener('click', () => sessionCommand('acknowledge'));
$('estop').addEventListener('click', estop);
$('history-btn').addEventListener('click', loadHistory);
$('show-before').addEventListener('change', () => viewer.showCloud('before', $('show-before').checked));
$('clip').addEventListener('input', () => viewer.setClip(Number($('clip').value) / 100));
$('view-all').addEventListener('click', () => viewer.viewAll());
$('thickness').addEventListener('change', () => showThickness().catch((e) => banner(`thickness: ${e.message}`)));
window.addEventListener('keydown', (ev) => { if (ev.key === 'Escape' && role) estop(); });

enableByRole();
showServer();
if (getToken()) { $('token').value = getToken(); signIn(getToken()); }
