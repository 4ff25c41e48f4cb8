// Live telemetry: the session's WebSocket (auto-reconnect, dropped-frame banner) into uPlot
// charts of force, sound, the five class beliefs of the ABF and, beside them, the network's raw
// posterior it filtered, and an ABF state timeline.
import uPlot from 'uplot';
import 'uplot/dist/uPlot.min.css';
import { getToken } from './api.js';

const WINDOW = 600;  // frames kept in the charts (60 s at 10 Hz)
// The bone-state names, in the ABI's order; replaced by the server's own list
// (GET /api/v1/system → vocabulary.bone_states) at start-up.
export const CLASSES = ['air', 'outer_cortical', 'cancellous', 'inner_cortical', 'breakthrough'];
export function setVocabulary(v) {
  if (v && Array.isArray(v.bone_states) && v.bone_states.length === CLASSES.length)
    CLASSES.splice(0, CLASSES.length, ...v.bone_states);
}
const CLASS_COLORS = ['#8899aa', '#e0a030', '#d05050', '#9050d0', '#30c060'];

function chart(el, title, series) {
  return new uPlot({
    title, width: el.clientWidth || 400, height: 150,
    scales: { x: { time: false } },
    series: [{ label: 't (s)' }, ...series],
    axes: [{ stroke: '#aaa' }, { stroke: '#aaa' }],
  }, [[], ...series.map(() => [])], el);
}

export class LiveView {
  constructor(els, handlers) {
    this.els = els;
    this.h = handlers;
    this.force = chart(els.force, 'force |F| (N)', [{ label: '|F|', stroke: '#e0a030' }]);
    this.sound = chart(els.sound, 'sound (dB FS)', [{ label: 'level', stroke: '#30a0e0' }]);
    this.belief = chart(els.belief, 'ABF belief',
      CLASSES.map((c, i) => ({ label: c, stroke: CLASS_COLORS[i] })));
    this.raw = chart(els.raw, 'network posterior (raw, before the ABF)',
      CLASSES.map((c, i) => ({ label: c, stroke: CLASS_COLORS[i] })));
    this.reset();
  }

  reset() {
    this.data = { t: [], f: [], s: [], b: CLASSES.map(() => []), r: CLASSES.map(() => []) };
    this.els.timeline.replaceChildren();
    this.lastState = null;
  }

  // replay: play an ended session's recording back (speed × real time) in the same view.
  connect(sessionId, replay = false, speed = 20) {
    this.close();
    this.sessionId = sessionId;
    this.closedByUs = false;
    this.ended = false;
    const proto = location.protocol === 'https:' ? 'wss' : 'ws';
    const extra = replay ? `&replay=1&speed=${speed}` : '';
    const ws = new WebSocket(`${proto}://${location.host}/api/v1/sessions/${sessionId}/live?rate_hz=20${extra}&access_token=${encodeURIComponent(getToken())}`);
    this.ws = ws;
    ws.onmessage = (ev) => this.onMessage(JSON.parse(ev.data));
    ws.onclose = () => {
      if (this.closedByUs || this.ended) return;
      this.h.banner('Connection to the live feed lost — reconnecting…');
      setTimeout(() => { if (!this.ended && this.sessionId === sessionId) this.connect(sessionId); }, 1000);
    };
    ws.onopen = () => this.h.banner(null);
  }

  close() {
    this.closedByUs = true;
    if (this.ws) this.ws.close();
    this.ws = null;
  }

  onMessage(m) {
    switch (m.type) {
      case 'snapshot':
        this.ended = false;
        if (m.replay) document.body.dataset.replay = 'playing';
        this.h.state(m.session.state, m.session);
        for (const e of m.events) this.h.event(e);
        if (m.frame) this.onFrame(m.frame);
        break;
      case 'frame': this.onFrame(m); break;
      case 'event': this.h.event(m.event); break;
      case 'state': this.h.state(m.state); break;
      case 'dropped': this.h.banner(`Your connection is slow: ${m.frames} live frames dropped (the robot is not affected).`); break;
      case 'end':
        this.ended = true;
        if (m.replay) document.body.dataset.replay = 'ended';
        this.h.state(m.session.state, m.session);
        this.h.end(m.session);
        break;
      default: break;
    }
  }

  onFrame(f) {
    const d = this.data;
    d.t.push(f.time_s); d.f.push(f.force_n); d.s.push(f.sound_db);
    CLASSES.forEach((_, i) => d.b[i].push(f.belief[i]));
    // A replay has no raw posterior (only the recorded state): its chart stays empty.
    CLASSES.forEach((_, i) => d.r[i].push(f.raw ? f.raw[i] : null));
    if (d.t.length > WINDOW) {
      d.t.shift(); d.f.shift(); d.s.shift(); d.b.forEach((a) => a.shift()); d.r.forEach((a) => a.shift());
    }
    this.force.setData([d.t, d.f]);
    this.sound.setData([d.t, d.s]);
    this.belief.setData([d.t, ...d.b]);
    this.raw.setData([d.t, ...d.r]);
    if (f.raw) this.els.raw.dataset.frames = String(Number(this.els.raw.dataset.frames || 0) + 1);
    if (f.state !== this.lastState) {
      const span = document.createElement('span');
      span.className = `st st-${f.state}`;
      span.textContent = `${f.time_s.toFixed(1)} s ${f.state}`;
      this.els.timeline.append(span);
      this.lastState = f.state;
    }
    this.h.frame(f);
  }
}
