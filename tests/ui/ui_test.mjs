// End-to-end test of the browser UI in Debian's Chromium (headless, driven by playwright-core)
// against a real craniod with the simulated robot: sign in, see the phantom, pick on the skull,
// plan and see the trajectory drawn, a refusal shown next to its field, a whole simulated
// craniotomy to its truth, and E-STOP stopping a second run; then the surgeon's views on a real
// CT (headsq.mha): the three slices with the plan and the tool on them, and the thickness
// colour map. Screenshots go to the artefacts folder; any console error fails the test.
//   node tests/ui/ui_test.mjs CRANIOD PLUGIN_DIR WEB_DIST ARTEFACTS_DIR UI_PACKAGE_JSON CRANIO_CAMERA SHARED_DATA
import { spawn, execFileSync } from 'node:child_process';
import { createRequire } from 'node:module';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import assert from 'node:assert/strict';

const [craniod, plugins, web, artefacts, uiPackage, camera, sharedData] = process.argv.slice(2);
const { chromium } = createRequire(path.resolve(uiPackage))('playwright-core');
fs.mkdirSync(artefacts, { recursive: true });
const work = fs.mkdtempSync(path.join(os.tmpdir(), 'cranio-ui-'));

async function waitFor(pred, ms, what) {
  const until = Date.now() + ms;
  while (Date.now() < until) {
    if (await pred()) return;
    await new Promise((r) => setTimeout(r, 50));
  }
  throw new Error(`timed out waiting for ${what}`);
}

const server = spawn(craniod, ['--port', '0', '--igtl-port', '0', '--data-dir', path.join(work, 'data'), '--plugin-dir', plugins,
  '--web-root', web, '--seed-phantom', '--ready-file', path.join(work, 'ready'),
  '--initial-token-file', path.join(work, 'token')], { stdio: ['ignore', 'ignore', 'pipe'] });
let serverLog = '';
server.stderr.on('data', (d) => { serverLog += d; });
let browser, page;
let failed = false;
try {
  await waitFor(() => fs.existsSync(path.join(work, 'ready')) && fs.readFileSync(path.join(work, 'ready'), 'utf8').trim(), 10000, 'craniod');
  const url = `http://127.0.0.1:${fs.readFileSync(path.join(work, 'ready'), 'utf8').trim()}/`;
  const token = fs.readFileSync(path.join(work, 'token'), 'utf8').trim();
  browser = await chromium.launch({
    executablePath: '/usr/bin/chromium',
    args: ['--headless=new', '--no-sandbox', '--disable-gpu', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
      '--disable-quic', '--no-first-run', '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
  page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
  const errors = [];
  // The one refusal the test provokes (radius −1) is logged by the browser as a failed
  // resource; every other console error counts.
  let expectedRefusals = 1;
  page.on('console', (m) => {
    if (m.type() !== 'error') return;
    if (m.text().includes('422') && m.location().url.endsWith('/api/v1/plans') && expectedRefusals-- > 0) return;
    errors.push(`${m.text()} (${m.location().url})`);
  });
  page.on('pageerror', (e) => errors.push(String(e)));
  const shot = (name) => page.screenshot({ path: path.join(artefacts, `${name}.png`) });

  await page.goto(url);
  await page.fill('#token', token);
  await page.press('#token', 'Enter');  // keyboard: sign in
  await page.waitForFunction(() => document.getElementById('whoami').textContent.includes('(admin)'));
  await page.waitForSelector('#scene[data-mesh-triangles]', { state: 'attached' });
  assert.ok(Number(await page.getAttribute('#scene', 'data-mesh-triangles')) > 10000);
  await shot('1-model');

  // Upload the phantom through the file input (the same bytes: the same model comes back).
  const stl = path.join(work, 'phantom.stl');
  fs.writeFileSync(stl, Buffer.from(await (await fetch(`${url}api/v1/models/1/mesh`,
    { headers: { Authorization: `Bearer ${token}` } })).arrayBuffer()));
  await page.setInputFiles('#file', stl);
  await page.waitForFunction(() => document.querySelectorAll('#model option').length >= 1 &&
    document.getElementById('model-stats').textContent.includes('mesh'));

  // Picking: a click on the skull fills the centre and the axis.
  const box = await page.locator('#scene canvas').boundingBox();
  await page.mouse.click(box.x + box.width / 2, box.y + box.height / 2);
  await page.waitForFunction(() => document.getElementById('center').value.split(',').length === 3);
  assert.equal((await page.inputValue('#axis')).split(',').length, 3);

  // A refusal lands next to its field.
  await page.fill('#radius', '-1');
  await page.click('#plan-btn');
  await page.waitForSelector('#radius.bad');
  assert.notEqual(await page.textContent('#plan-error'), '');

  // The window at the vertex, the axis from the surface.
  await page.fill('#center', '0, 0, 71.3');
  await page.fill('#axis', '');
  await page.fill('#radius', '4');
  await page.fill('#pitch', '0.5');
  await page.click('#plan-btn');
  await page.waitForSelector('#scene[data-main-points]', { state: 'attached' }).catch(async (e) => {
    throw new Error(`no trajectory drawn: ${await page.textContent('#plan-error')} (${e.message})`);
  });
  assert.ok(Number(await page.getAttribute('#scene', 'data-main-points')) > 100);
  assert.ok(Number(await page.getAttribute('#scene', 'data-aux-points')) > 10);
  assert.ok(Number(await page.getAttribute('#chart-thickness', 'data-samples')) > 10);
  assert.equal(await page.getAttribute('#scene', 'data-zoomed-to'), '0.0,0.0,71.3', 'the view went to the window');
  assert.ok(await page.locator('#slices').isHidden(), 'a mesh model has no slice views');
  const [download] = await Promise.all([page.waitForEvent('download'), page.click('text=T_main CSV')]);
  const csv = fs.readFileSync(await download.path(), 'utf8');
  assert.ok(csv.startsWith('x_mm,y_mm,z_mm'), `the CSV download: ${csv.slice(0, 40)}`);
  await shot('2-plan');

  // Registration: the simulated camera's cloud and its JSON, seen over the model.
  const view = path.join(work, 'view.pcd'), viewJson = path.join(work, 'view.json');
  fs.writeFileSync(viewJson, execFileSync(camera, ['--out', view]));
  await page.setInputFiles('#cloud', view);
  await page.setInputFiles('#camera', viewJson);
  await page.click('#reg-btn');
  await page.waitForFunction(() => document.getElementById('reg-result').textContent.includes('fitness'), null, { timeout: 120000 });
  assert.ok(!(await page.textContent('#reg-result')).includes('NOT acceptable'), await page.textContent('#reg-result'));
  assert.ok(Number(await page.getAttribute('#scene', 'data-cloud-after')) > 1000);
  await page.check('#show-before');
  await shot('2b-registration');

  // Landmarks instead of the guess: four points picked on the skull, their camera positions
  // typed (the truth from the camera JSON plus a millimetre of picking error).
  const truth = JSON.parse(fs.readFileSync(viewJson, 'utf8')).T_camera_model;
  await page.click('#view-all');  // the plan turned the view to the window; landmarks need the whole head
  assert.equal(await page.getAttribute('#scene', 'data-zoomed-to'), null);
  await page.click('#landmarks-box summary');
  await page.check('#lm-pick');
  const offsets = [[-40, -10], [40, -10], [0, 35], [0, -45], [-70, 20], [70, 20], [25, 25], [-25, -30]];
  for (const [dx, dy] of offsets) {
    if ((await page.locator('#landmarks tbody tr').count()) >= 4) break;
    await page.mouse.click(box.x + box.width / 2 + dx, box.y + box.height / 2 + dy);
    await page.waitForTimeout(100);
  }
  const rows = page.locator('#landmarks tbody tr');
  assert.ok((await rows.count()) >= 3, `landmarks picked: ${await rows.count()}`);
  assert.equal(await page.getAttribute('#scene', 'data-landmarks'), String(await rows.count()));
  for (let i = 0; i < (await rows.count()); ++i) {
    const m = JSON.parse(await rows.nth(i).getAttribute('data-model'));
    const c = [0, 1, 2].map((k) => truth[k][0] * m[0] + truth[k][1] * m[1] + truth[k][2] * m[2] + truth[k][3] +
      (k === i % 3 ? 1.0 : -0.5));
    await rows.nth(i).locator('.lm-camera').fill(c.map((x) => x.toFixed(2)).join(', '));
  }
  await page.uncheck('#lm-pick');
  await page.check('#lm-use');
  await page.click('#reg-btn');
  await page.waitForFunction(() => document.getElementById('reg-result').textContent.includes('from landmarks'), null, { timeout: 120000 });
  const lmText = await page.textContent('#reg-result');
  assert.ok(!lmText.includes('NOT acceptable'), lmText);
  await shot('2c-landmarks');

  // A whole simulated craniotomy, watched live.
  await page.fill('#speed', '50');
  await page.click('#create-btn');
  await page.waitForFunction(() => document.body.dataset.sessionState === 'armed');
  await page.click('#start-btn');
  await page.waitForSelector('.ev-breakthrough_detected', { timeout: 120000 });
  await shot('3-breakthrough');
  await page.waitForFunction(() => document.body.dataset.truth, null, { timeout: 120000 });
  assert.equal(await page.evaluate(() => document.body.dataset.sessionState), 'done');
  assert.equal(await page.evaluate(() => document.body.dataset.truth), 'ok', 'flap free without injury');
  assert.ok((await page.locator('#timeline .st').count()) >= 3, 'an ABF state timeline');
  assert.ok(Number(await page.getAttribute('#chart-raw', 'data-frames')) > 10, 'the raw posterior beside the belief');
  await shot('4-done');

  // A second run, stopped by E-STOP.
  await page.fill('#speed', '1');
  await page.click('#create-btn');
  await page.waitForFunction(() => document.body.dataset.sessionState === 'armed');
  await page.click('#start-btn');
  await page.waitForFunction(() => document.body.dataset.sessionState === 'running', null, { timeout: 10000 });
  await page.click('#estop');
  await page.waitForFunction(() => document.body.dataset.sessionState === 'aborted', null, { timeout: 10000 });
  await page.waitForSelector('.ev-estop');
  await shot('5-estop');

  // History: replay the finished craniotomy in the same live view.
  await page.click('#history-btn');
  await page.waitForSelector('#history .history-open');
  await page.fill('#speed', '50');
  const doneRow = page.locator('#history tr', { hasText: 'done' }).locator('.history-open');
  await doneRow.first().click();
  await page.waitForFunction(() => document.body.dataset.replay === 'ended', null, { timeout: 60000 });
  assert.ok((await page.locator('#timeline .st').count()) >= 3, 'the replay drew the state timeline');
  await page.waitForSelector('.ev-breakthrough_detected');
  await shot('6-replay');

  // The surgeon's views on a real CT: VTK's head CT, uploaded at its bone threshold.
  const up = await fetch(`${url}api/v1/models?name=headsq.mha&iso_hu=1150`, {
    method: 'POST', headers: { Authorization: `Bearer ${token}`, 'Content-Type': 'application/octet-stream' },
    body: fs.readFileSync(path.join(sharedData, 'ct', 'headsq.mha')),
  });
  assert.ok(up.ok, `headsq upload: ${up.status}`);
  const ct = await up.json();
  await page.reload();  // signed in again from the tab's token; the new model is listed
  await page.waitForFunction((id) => [...document.querySelectorAll('#model option')].some((o) => o.value === String(id)), ct.id);
  await page.selectOption('#model', String(ct.id));
  await page.waitForFunction(() => document.getElementById('slices').dataset.drawn === '3');
  assert.ok(await page.locator('#slices').isVisible());
  // The upper frontal surface, where the planner plans on headsq (tests/unit/model_import_test).
  await page.fill('#center', '128.548, 20.6398, 16.0');
  await page.fill('#axis', '');
  await page.fill('#radius', '4');
  await page.fill('#pitch', '1.5');
  await page.click('#plan-btn');
  await page.waitForFunction(() => ['axial', 'coronal', 'sagittal']
    .reduce((n, a) => n + Number(document.getElementById(`slice-${a}`).dataset.planPoints || 0), 0) > 20, null, { timeout: 30000 })
    .catch(async (e) => { throw new Error(`no plan on the slices: ${await page.textContent('#plan-error')} (${e.message})`); });
  // The slices went through the window's centre: the sagittal one is at x ≈ 128.5 mm.
  const idx = await page.evaluate(() => ['axial', 'coronal', 'sagittal'].map((a) => Number(document.getElementById(`slice-${a}-index`).value)));
  assert.ok(idx.every((i) => i > 0), `slice indices ${idx}`);
  for (const a of ['axial', 'coronal', 'sagittal']) await page.locator(`#slice-${a}`).screenshot({ path: path.join(artefacts, `7-slice-${a}.png`) });
  // Walk a slice with its slider: a new image comes.
  const walked = Math.max(0, idx[0] - 10);
  await page.evaluate((i) => {
    const r = document.getElementById('slice-axial-index');
    r.value = String(i);
    r.dispatchEvent(new Event('input'));
  }, walked);
  await page.waitForFunction((i) => document.querySelector('#slice-axial ~ figcaption').textContent.startsWith(`axial ${i + 1}/`), walked);
  await page.check('#thickness');
  await page.waitForSelector('#scene[data-thickness-colored]', { state: 'attached', timeout: 60000 });
  assert.ok(Number(await page.getAttribute('#scene', 'data-thickness-colored')) > 1000);
  await shot('8-thickness');
  // A session on the CT: the tool tip drawn on the slices (stopped while it mills).
  await page.fill('#speed', '2');
  await page.click('#create-btn');
  await page.waitForFunction(() => document.body.dataset.sessionState === 'armed', null, { timeout: 30000 })
    .catch(async (e) => { throw new Error(`no session on the CT: ${await page.textContent('#session-error')} (${e.message})`); });
  await page.click('#start-btn');
  await page.waitForSelector('#slice-coronal[data-tool]', { state: 'attached', timeout: 30000 });
  await page.waitForTimeout(1500);
  await page.locator('#slices').screenshot({ path: path.join(artefacts, '9-slices-tool.png') });
  await page.click('#abort-btn');
  await page.waitForFunction(() => document.body.dataset.sessionState === 'aborted', null, { timeout: 10000 });

  assert.deepEqual(errors, [], 'no console errors');
  console.log('ui e2e: all passed; screenshots in', artefacts);
} catch (e) {
  failed = true;
  console.error('ui e2e failed:', e);
  if (page) {
    console.error('page state:', await page.evaluate(() => ({
      state: document.body.dataset.sessionState, events: document.getElementById('events').innerText.slice(0, 1500),
      session: document.getElementById('session-error').textContent, reg: document.getElementById('reg-result').textContent,
    })).catch(() => 'unavailable'));
    await page.screenshot({ path: path.join(artefacts, 'failure.png') }).catch(() => {});
  }
  console.error(serverLog.split('\n').slice(-20).join('\n'));
} finally {
  if (browser) await browser.close();
  server.kill('SIGTERM');
  fs.rmSync(work, { recursive: true, force: true });
}
process.exit(failed ? 1 : 0);
