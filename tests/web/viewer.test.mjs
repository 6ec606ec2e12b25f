// The viewer in a real headless Chromium (Debian's, driven by playwright-core): the page
// loads without console errors, the 3D canvas is not blank, playback advances the frame
// number (and its rate is measured), a click on the timeline lists neighbours whose distances
// equal `quadmotion search pose`, a range gives LNG matches, and a dropped DeepLabCut CSV
// shows a reconstruction. Screenshots go to $QUADMOTION_TEST_OUT.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import {
  CLI, SHARED, OUT, CHROMIUM, playwright, requireChromium, tempDir, synthDb, startServer, stopServer,
} from './support.mjs';

let server, browser, page, db;
const consoleErrors = [];

before(async () => {
  requireChromium();
  const dir = tempDir('viewer');
  db = synthDb(dir);  // the default synthetic database: 36,000 frames, as `quadmotion demo` makes it
  server = await startServer(db);
  const { chromium } = await playwright();
  browser = await chromium.launch({
    executablePath: CHROMIUM,
    args: ['--no-sandbox', '--use-gl=swiftshader', '--enable-unsafe-swiftshader'],
  });
  page = await browser.newPage({ viewport: { width: 1400, height: 860 } });
  page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
  page.on('pageerror', (e) => consoleErrors.push(String(e)));
  // The page may reach nothing but the server.
  await page.route('**/*', (route) => {
    const u = new URL(route.request().url());
    if (`${u.protocol}//${u.host}/` === server.url || u.protocol === 'data:') return route.continue();
    consoleErrors.push(`request outside the server: ${u}`);
    return route.abort();
  });
  await page.goto(server.url);
  await page.waitForFunction(() => window.qm && window.qm.state.trial && window.qm.state.data);
});

after(async () => {
  if (browser) await browser.close();
  if (server) {
    const code = await stopServer(server, 'SIGTERM');
    assert.equal(code, 0, `serve exits 0 on SIGTERM: ${server.stderr()}`);
    assert.match(server.stderr(), /stopped \(SIGTERM\)/);
  }
});

function shot(name) {
  fs.mkdirSync(OUT, { recursive: true });
  return page.screenshot({ path: path.join(OUT, `viewer-${name}.png`) });
}

test('the trial list and the canvas are drawn', async () => {
  const items = await page.locator('#trials li').count();
  assert.ok(items >= 2, `trial list has ${items} entries`);
  await page.waitForFunction(() => window.qm.stats.rendered > 2 || window.qm.stats.total > 2);
  const px = await page.evaluate(() => window.qm.pixels());
  const share = px.differ / (px.width * px.height);
  assert.ok(share > 0.01, `canvas shows the grid and the figure: ${(100 * share).toFixed(2)}% of pixels differ from the background`);
  assert.ok(px.colours > 8, `canvas has ${px.colours} colours`);
  // Recognition and footfalls arrive on the timeline.
  await page.waitForFunction(() => document.querySelector('#legend').textContent.includes('voting'), null, { timeout: 60000 });
  await shot('trial');
});

test('playback advances the frame number; keyboard steps it', async () => {
  const f0 = Number(await page.getAttribute('#frame', 'data-frame'));
  await page.keyboard.press('Space');
  const t0 = await page.evaluate(() => [performance.now(), window.qm.stats.total]);
  await page.waitForTimeout(3000);
  const t1 = await page.evaluate(() => [performance.now(), window.qm.stats.total]);
  await page.keyboard.press('Space');
  const f1 = Number(await page.getAttribute('#frame', 'data-frame'));
  const fps = ((t1[1] - t0[1]) * 1000) / (t1[0] - t0[0]);
  const trial = await page.evaluate(() => [window.qm.state.trial.name, window.qm.state.nFrames]);
  const frames = await page.evaluate(() => fetch('/api/info').then((r) => r.json()).then((j) => j.frames));
  console.log(`# playback: ${fps.toFixed(1)} frames/s rendered over ${((t1[0] - t0[0]) / 1000).toFixed(1)} s, ` +
    `trial ${trial[0]} (${trial[1]} frames) of a ${frames}-frame database, headless Chromium (SwiftShader)`);
  fs.writeFileSync(path.join(OUT, 'viewer-playback.json'), JSON.stringify({ fps, trial: trial[0], frames }));
  assert.notEqual(f1, f0, `frame number moved from ${f0}`);
  assert.ok(fps >= 20, `playback renders ${fps.toFixed(1)} frames/s`);
  await page.keyboard.press('ArrowRight');
  assert.equal(Number(await page.getAttribute('#frame', 'data-frame')), f1 + 1);
  await page.keyboard.press('ArrowLeft');
  assert.equal(Number(await page.getAttribute('#frame', 'data-frame')), f1);
});

test('a click on the timeline lists the neighbours of `quadmotion search pose`', async () => {
  const box = await page.locator('#timeline').boundingBox();
  await page.mouse.click(box.x + box.width * 0.4, box.y + 40);
  await page.waitForFunction(() => Number(document.querySelector('#neighbours').dataset.count || 0) > 0);
  const frame = Number(await page.getAttribute('#neighbours', 'data-frame'));
  const shown = await page.$$eval('#neighbours li', (lis) => lis.map((li) => ({
    trial: li.dataset.trial, frame: Number(li.dataset.frame), distance: Number(li.dataset.distance), text: li.textContent })));
  const trial = await page.evaluate(() => window.qm.state.trial.name);
  const cli = JSON.parse(execFileSync(CLI, ['search', 'pose', db, '--query', `${trial}:${frame}`, '--k', String(shown.length), '--json']).toString());
  assert.equal(shown.length, 16);
  assert.equal(cli.neighbours.length, shown.length);
  cli.neighbours.forEach((n, i) => {
    assert.equal(shown[i].trial, n.trial, `rank ${i + 1} trial`);
    assert.equal(shown[i].frame, n.frame, `rank ${i + 1} frame`);
    assert.equal(shown[i].distance, n.distance, `rank ${i + 1} distance`);
    assert.ok(shown[i].text.includes(n.distance.toFixed(3)), shown[i].text);
  });
  const ghosts = await page.evaluate(() => window.qm.ghosts());
  assert.ok(ghosts >= 1, `ghost figures drawn: ${ghosts}`);
  await shot('neighbours');
});

test('a range on the timeline gives LNG matches that play beside the query', async () => {
  const box = await page.locator('#timeline').boundingBox();
  await page.keyboard.down('Shift');
  await page.mouse.move(box.x + box.width * 0.2, box.y + 40);
  await page.mouse.down();
  await page.mouse.move(box.x + box.width * 0.25, box.y + 40, { steps: 4 });
  await page.mouse.up();
  await page.keyboard.up('Shift');
  await page.waitForFunction(() => document.querySelectorAll('#matches li').length > 0, null, { timeout: 30000 });
  await page.locator('#matches li').first().click();
  await page.waitForFunction(() => window.qm.state.match !== null);
  await page.waitForTimeout(500);
  const title = await page.textContent('#lng-title');
  assert.match(title, /query \d+ ↔ .+ \d+/);
  await shot('matches');
  await page.keyboard.press('Space');
});

test('a dropped DeepLabCut CSV shows its reconstruction', async () => {
  const shared = SHARED && path.join(SHARED, 'horse-dlc', 'CollectedData_lyphardcross.csv');
  let name, text;
  if (shared && fs.existsSync(shared)) {
    // Its three header rows and the first 40 labelled images: the reconstruction costs
    // 0.1-0.3 s per frame here, and all 301 would take over a minute.
    name = path.basename(shared);
    text = fs.readFileSync(shared, 'utf8').split('\n').slice(0, 43).join('\n') + '\n';
  } else {
    // A generated stand-in: a database trial seen from its left side (orthographic, 0.5 px
    // per mm, image y down), written as DeepLabCut labels with the horse-dlc part names.
    console.log(`# shared data not found (${shared}): dropping a generated DeepLabCut file instead`);
    name = 'generated.csv';
    text = await page.evaluate(generatedDlc);
  }
  await page.evaluate(([n, t]) => {
    const dt = new DataTransfer();
    dt.items.add(new File([t], n, { type: 'text/csv' }));
    document.dispatchEvent(new DragEvent('drop', { dataTransfer: dt, bubbles: true, cancelable: true }));
  }, [name, text]);
  await page.waitForFunction(() => Number(document.querySelector('#recon-info').dataset.reconstructed || 0) > 0,
    null, { timeout: 120000 });
  const info = await page.textContent('#recon-info');
  assert.match(info, /estimated view azimuth -?\d+(\.\d)?°, elevation -?\d+(\.\d)?°/);
  const px = await page.evaluate(() => window.qm.pixels());
  assert.ok(px.differ / (px.width * px.height) > 0.005, 'the reconstruction is drawn');
  const twoD = await page.evaluate(() => {
    const c = document.querySelector('#view2d');
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    let ink = 0;
    for (let i = 0; i < d.length; i += 4) if (d[i] < 200) ink++;
    return { hidden: c.hidden, ink };
  });
  assert.equal(twoD.hidden, false);
  assert.ok(twoD.ink > 50, `2D input drawn (${twoD.ink} dark pixels)`);
  await shot('reconstruction');
});

// Runs in the page: DeepLabCut CSV text of the first 60 frames of the shown trial.
async function generatedDlc() {
  const t = window.qm.state.trial;
  const js = await (await fetch(`/api/trials/${t.id}/frames?first=0&last=59`)).json();
  const roles = t.markerset.roles;
  const idx = (role) => t.markers.map((m, i) => [m, i]).filter(([m]) => roles[m] === role).map(([, i]) => i);
  const parts = [['nose', idx('head')], ['withers', idx('root')], ['croup', idx('heading')],
    ['LF_hoof_tip', idx('hoof_lf')], ['RF_hoof_tip', idx('hoof_rf')], ['LH_hoof_tip', idx('hoof_lh')], ['RH_hoof_tip', idx('hoof_rh')]];
  const head = ['scorer,,', 'bodyparts,,', 'coords,,'];
  for (const [p] of parts) { head[0] += ',gen,gen'; head[1] += `,${p},${p}`; head[2] += ',x,y'; }
  const rows = js.frames.map((fr, f) => {
    let row = `labeled-data,generated,img${String(f).padStart(3, '0')}.png`;
    for (const [, ms] of parts) {
      const x = ms.reduce((s, m) => s + fr[m * 3], 0) / ms.length, z = ms.reduce((s, m) => s + fr[m * 3 + 2], 0) / ms.length;
      row += `,${1000 - 0.5 * x},${1200 - 0.5 * z}`;
    }
    return row;
  });
  return [...head, ...rows].join('\n') + '\n';
}

test('no console errors', () => {
  assert.deepEqual(consoleErrors, []);
});
