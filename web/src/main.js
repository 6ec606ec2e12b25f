// The quadmotion viewer: a trial browser, 3D playback of the stick figure, a timeline with
// recognition votes and footfalls, pose kNN with ghost figures, LNG motion matches played side
// by side, and reconstruction of a dropped DeepLabCut CSV. Everything comes from the server's
// JSON API (docs/server.md); the page loads nothing from elsewhere.
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { Figure, MM } from './figure.js';
import { Timeline, CLASS_COLOURS } from './timeline.js';

const $ = (id) => document.getElementById(id);

// ---- API ----
async function api(path, options) {
  const r = await fetch(path, options);
  if (!r.ok) {
    let message = `${r.status} ${r.statusText}`;
    try { message = (await r.json()).error || message; } catch (_) { /* not JSON */ }
    throw new Error(message);
  }
  return r;
}
const getJson = async (path) => (await api(path)).json();

function setStatus(text) { $('status').textContent = text; }

// ---- state ----
const S = {
  trial: null,        // /api/trials/ID
  data: null,         // Float32Array frames x markers x 3 (mm)
  nFrames: 0,
  fps: 0,
  frame: 0,           // fractional playback position (source frames)
  playing: false,
  speed: 1,
  neighbours: null,   // the last pose search answer
  knnFrame: -1,
  match: null,        // {trial, start, end, data, range}
  recon: null,        // the /api/reconstruct answer
  mode: 'trial',      // 'trial' or 'recon'
  cache: new Map(),   // trial id -> {meta, data}
};
const stats = { rendered: 0, total: 0, since: performance.now(), fps: 0, advanced: 0 };

// ---- 3D scene ----
const holder = $('view3d');
const renderer = new THREE.WebGLRenderer({ antialias: true });
renderer.setPixelRatio(1);
holder.appendChild(renderer.domElement);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0xf7f8fb);
const camera = new THREE.PerspectiveCamera(40, 1, 0.05, 200);
camera.up.set(0, 0, 1);
camera.position.set(1.2, -5.5, 2.0);
const controls = new OrbitControls(camera, renderer.domElement);
controls.target.set(0, 0, 0.9);
controls.update();
const grid = new THREE.GridHelper(10, 20, 0x9aa3b8, 0xd5d9e2);
grid.rotation.x = Math.PI / 2;  // the XY plane: Z is up
scene.add(grid);
const axes = new THREE.AxesHelper(0.5);
scene.add(axes);
let figure = null, matchFigure = null, ghosts = [], viewArrow = null;

function resize() {
  const w = holder.clientWidth, h = holder.clientHeight;
  renderer.setSize(w, h, false);
  renderer.domElement.style.width = `${w}px`;
  renderer.domElement.style.height = `${h}px`;
  camera.aspect = w / Math.max(1, h);
  camera.updateProjectionMatrix();
  timeline.redraw();
}

const timeline = new Timeline($('timeline'));
window.addEventListener('resize', resize);

// ---- trial browser ----
let allTrials = [];
async function loadTrialList() {
  const info = await getJson('/api/info');
  $('dbinfo').textContent = `${info.trials} trials, ${info.frames} frames, ${info.writable ? 'writable' : 'read-only'}`;
  for (const [key, values] of [['subject', info.subjects], ['session', info.sessions], ['label', info.labels]]) {
    const sel = $(`f-${key}`);
    for (const v of values) sel.add(new Option(v || '(none)', v));
  }
  await filterTrials();
}

async function filterTrials() {
  const q = new URLSearchParams();
  for (const key of ['subject', 'session', 'label']) if ($(`f-${key}`).value) q.set(key, $(`f-${key}`).value);
  if ($('f-name').value) q.set('name', $('f-name').value);
  const res = await getJson(`/api/trials?${q}`);
  allTrials = res.trials;
  const ul = $('trials');
  ul.replaceChildren();
  for (const t of res.trials) {
    const li = document.createElement('li');
    li.textContent = `${t.name}  ·  ${t.label}  ·  ${t.frames} fr @ ${t.fps} Hz`;
    li.dataset.id = t.id;
    if (S.trial && S.trial.id === t.id) li.classList.add('active');
    li.onclick = () => loadTrial(t.id);
    ul.appendChild(li);
  }
}
for (const key of ['subject', 'session', 'label']) $(`f-${key}`).onchange = filterTrials;
$('f-name').oninput = filterTrials;

async function trialData(id) {
  if (S.cache.has(id)) return S.cache.get(id);
  const [meta, buf] = await Promise.all([
    getJson(`/api/trials/${id}`),
    api(`/api/trials/${id}/frames?format=f32`).then((r) => r.arrayBuffer()),
  ]);
  const entry = { meta, data: new Float32Array(buf) };
  S.cache.set(id, entry);
  return entry;
}

function clearGhosts() {
  for (const g of ghosts) g.dispose(scene);
  ghosts = [];
}

function clearMatch() {
  if (matchFigure) matchFigure.dispose(scene);
  matchFigure = null;
  S.match = null;
}

async function loadTrial(id) {
  setStatus('loading trial...');
  const { meta, data } = await trialData(id);
  leaveRecon();
  clearGhosts();
  clearMatch();
  S.trial = meta;
  S.data = data;
  S.nFrames = meta.frames;
  S.fps = meta.fps;
  S.frame = 0;
  S.neighbours = null;
  $('neighbours').replaceChildren();
  $('matches').replaceChildren();
  $('knn-title').textContent = '';
  $('lng-title').textContent = '';
  for (const li of $('trials').children) li.classList.toggle('active', Number(li.dataset.id) === id);
  if (figure) figure.dispose(scene);
  figure = new Figure(scene, meta.edges, meta.markers.length, { pointSize: 0.05 });
  $('scrub').max = String(Math.max(0, S.nFrames - 1));
  timeline.frames = S.nFrames;
  timeline.recognition = null;
  timeline.cycles = null;
  timeline.range = null;
  timeline.idleText = 'recognising...';
  timeline.redraw();
  showFrame();
  setStatus(`${meta.name}: ${meta.label}, subject ${meta.subject}, session ${meta.session}`);
  // Footfalls and recognition arrive later; the trial plays meanwhile.
  getJson(`/api/trials/${id}/cycles`).then((c) => {
    if (S.trial && S.trial.id === id) { timeline.cycles = c; timeline.redraw(); }
  }).catch((e) => setStatus(e.message));
  getJson(`/api/recognize?trial=${id}`).then((r) => {
    if (!S.trial || S.trial.id !== id) return;
    timeline.recognition = r;
    timeline.redraw();
    $('legend').replaceChildren(...r.classes.map((c, i) => legendItem(c, CLASS_COLOURS[i % CLASS_COLOURS.length])),
      legendItem('unknown', '#b8bcc8'), document.createTextNode(
        `  ${r.method.toUpperCase()} voting, k = ${r.k}, w = ${r.window} at ${r.fps} Hz; segments: ` +
        r.segments.map((s) => `${s.source_first}-${s.source_last} ${s.label}`).join(', ')));
  }).catch((e) => setStatus(e.message));
}

function legendItem(name, colour) {
  const span = document.createElement('span');
  const sw = document.createElement('span');
  sw.className = 'swatch';
  sw.style.background = colour;
  span.append(sw, name);
  return span;
}

// ---- playback ----
function currentFrame() { return Math.min(S.nFrames - 1, Math.max(0, Math.floor(S.frame))); }

function showFrame() {
  if (S.mode === 'recon') return showReconFrame();
  if (!S.data || !figure) return;
  const f = currentFrame();
  figure.set(S.data, f * S.trial.markers.length * 3);
  if (S.match) {
    const m = S.match;
    const [a, b] = m.range;
    const t = b > a ? (f - a) / (b - a) : 0;
    const mf = Math.round(m.start + Math.min(1, Math.max(0, t)) * (m.end - m.start));
    matchFigure.set(m.data, mf * m.nMarkers * 3);
    $('lng-title').textContent = `query ${f} ↔ ${m.trial} ${mf}`;
  }
  for (const g of ghosts) g.setVisible(f === S.knnFrame);
  $('frame').textContent = `frame ${f} / ${S.nFrames - 1}`;
  $('frame').dataset.frame = String(f);
  $('scrub').value = String(f);
  timeline.cursor = f;
}

function setPlaying(p) {
  S.playing = p;
  $('play').textContent = p ? 'pause' : 'play';
}
$('play').onclick = () => setPlaying(!S.playing);
$('speed').onchange = () => { S.speed = Number($('speed').value); };
$('scrub').oninput = () => { S.frame = Number($('scrub').value); showFrame(); };

function step(delta) {
  setPlaying(false);
  S.frame = Math.min(S.nFrames - 1, Math.max(0, currentFrame() + delta));
  showFrame();
}
window.addEventListener('keydown', (e) => {
  if (e.target instanceof HTMLInputElement && e.target.type !== 'range') return;
  if (e.code === 'Space') { e.preventDefault(); setPlaying(!S.playing); }
  else if (e.code === 'ArrowRight') { e.preventDefault(); step(e.shiftKey ? 10 : 1); }
  else if (e.code === 'ArrowLeft') { e.preventDefault(); step(e.shiftKey ? -10 : -1); }
  else if (e.code === 'ArrowUp' || e.code === 'ArrowDown') {
    e.preventDefault();
    const sel = $('speed');
    sel.selectedIndex = Math.min(sel.options.length - 1, Math.max(0, sel.selectedIndex + (e.code === 'ArrowUp' ? 1 : -1)));
    S.speed = Number(sel.value);
  }
});

let last = performance.now();
function animate(now) {
  const dt = Math.min(0.1, (now - last) / 1000);
  last = now;
  if (S.playing && S.nFrames > 1) {
    const before = currentFrame();
    S.frame += dt * S.fps * S.speed;
    const [lo, hi] = S.match ? S.match.range : [0, S.nFrames - 1];
    if (S.frame > hi + 0.999 || S.frame < lo) S.frame = lo;
    if (currentFrame() !== before) stats.advanced++;
    showFrame();
  }
  controls.update();
  renderer.render(scene, camera);
  timeline.draw();
  stats.rendered++;
  stats.total++;
  if (now - stats.since >= 1000) {
    stats.fps = (stats.rendered * 1000) / (now - stats.since);
    $('fps').textContent = `${stats.fps.toFixed(0)} fps`;
    stats.rendered = 0;
    stats.since = now;
  }
  requestAnimationFrame(animate);
}

// ---- timeline: click = pose kNN, shift-drag = LNG motion search ----
let drag = null;
$('timeline').addEventListener('mousedown', (e) => {
  if (!S.data || S.mode !== 'trial') return;
  const f = timeline.frameAt(e.clientX);
  if (e.shiftKey) { drag = f; timeline.range = [f, f]; return; }
  setPlaying(false);
  S.frame = f;
  showFrame();
  searchPose(f);
});
window.addEventListener('mousemove', (e) => {
  if (drag === null) return;
  const f = timeline.frameAt(e.clientX);
  timeline.range = [Math.min(drag, f), Math.max(drag, f)];
});
window.addEventListener('mouseup', () => {
  if (drag === null) return;
  drag = null;
  const [a, b] = timeline.range;
  if (b - a >= 4) searchMotion(a, b); else timeline.range = null;
});
$('knn-go').onclick = () => { if (S.data) searchPose(currentFrame()); };

async function searchPose(frame) {
  const k = Math.min(256, Math.max(1, Number($('knn-k').value) || 16));
  const exclude = $('knn-exclude').value;
  setStatus(`searching the ${k} nearest poses of frame ${frame}...`);
  const res = await getJson(`/api/search/pose?trial=${S.trial.id}&frame=${frame}&k=${k}&exclude=${exclude}`);
  S.neighbours = res;
  S.knnFrame = frame;
  $('knn-title').textContent = `of frame ${frame} (${res.unit})`;
  const ol = $('neighbours');
  ol.replaceChildren();
  clearGhosts();
  res.neighbours.forEach((n, i) => {
    const li = document.createElement('li');
    li.textContent = `${n.trial}  frame ${n.frame}  d = ${n.distance.toFixed(3)}`;
    li.dataset.trial = n.trial;
    li.dataset.frame = String(n.frame);
    li.dataset.distance = String(n.distance);
    li.title = 'open this trial at this frame';
    li.onclick = async () => { await loadTrial(n.trial_id); S.frame = n.frame; showFrame(); };
    ol.appendChild(li);
    if (i < 5 && n.ghost) {
      const meta = S.cache.get(n.trial_id)?.meta;
      const edges = meta ? meta.edges : S.trial.edges;
      const g = new Figure(scene, edges, n.ghost.length / 3, { color: 0xe07b1a, opacity: 0.35, pointSize: 0.025 });
      g.set(n.ghost.map((v) => (v === null ? NaN : v)));
      ghosts.push(g);
    }
  });
  ol.dataset.frame = String(frame);
  ol.dataset.count = String(res.neighbours.length);
  showFrame();
  setStatus(`${res.neighbours.length} nearest poses of frame ${frame} (exclude ${res.exclude}); ghosts: the first ${ghosts.length}`);
}

async function searchMotion(a, b) {
  setStatus(`LNG motion search for frames ${a}-${b}...`);
  const res = await getJson(`/api/search/motion?trial=${S.trial.id}&first=${a}&last=${b}&k=64&top=8&exclude=same-trial`);
  const ol = $('matches');
  ol.replaceChildren();
  $('lng-title').textContent = `of frames ${a}-${b}`;
  for (const m of res.matches) {
    const li = document.createElement('li');
    li.textContent = `${m.trial} (${m.label})  ${m.start}-${m.end}  cost ${m.cost.toFixed(1)}`;
    li.onclick = () => playMatch(m, [a, b], li);
    ol.appendChild(li);
  }
  setStatus(`${res.matches.length} motion matches for frames ${a}-${b} (${res.full_paths} full paths); click one to play it beside the query`);
}

async function playMatch(m, range, li) {
  const { meta, data } = await trialData(m.trial_id);
  clearMatch();
  for (const x of $('matches').children) x.classList.toggle('active', x === li);
  S.match = { trial: m.trial, start: m.start, end: m.end, data, nMarkers: meta.markers.length, range };
  matchFigure = new Figure(scene, meta.edges, meta.markers.length, { color: 0x2f9a4f });
  matchFigure.offset = [2.8, 0, 0];  // beside the query on screen: 2.8 m ahead of it
  S.frame = range[0];
  setPlaying(true);
  showFrame();
}

// ---- reconstruction of a dropped DeepLabCut CSV ----
const drop = $('drop');
for (const ev of ['dragenter', 'dragover']) document.addEventListener(ev, (e) => { e.preventDefault(); drop.classList.add('over'); });
document.addEventListener('dragleave', () => drop.classList.remove('over'));
document.addEventListener('drop', (e) => {
  e.preventDefault();
  drop.classList.remove('over');
  const file = e.dataTransfer.files[0];
  if (file) reconstructFile(file);
});
$('dlc-file').onchange = () => { if ($('dlc-file').files[0]) reconstructFile($('dlc-file').files[0]); };

async function reconstructFile(file) {
  setStatus(`reconstructing ${file.name}...`);
  const text = await file.text();
  let res;
  try {
    res = await (await api(`/api/reconstruct?name=${encodeURIComponent(file.name)}`, { method: 'POST', body: text })).json();
  } catch (e) {
    setStatus(e.message);
    $('recon-info').textContent = e.message;
    return;
  }
  enterRecon(res);
}

function enterRecon(res) {
  clearGhosts();
  clearMatch();
  S.mode = 'recon';
  S.recon = res;
  S.reconData = new Float32Array(res.poses.length * res.markers.length * 3);
  res.poses.forEach((p, f) => p.pose.forEach((v, i) => { S.reconData[f * res.markers.length * 3 + i] = v === null ? NaN : v; }));
  if (figure) figure.dispose(scene);
  figure = new Figure(scene, res.edges, res.markers.length, { color: 0x8f1f5f, pointSize: 0.05 });
  // Poses are normalised (root at the origin): stand the lowest marker on the grid.
  let minZ = 0;
  for (let i = 2; i < S.reconData.length; i += 3) if (Number.isFinite(S.reconData[i])) minZ = Math.min(minZ, S.reconData[i]);
  figure.offset = [0, 0, -minZ * MM];
  $('legend').replaceChildren();
  S.nFrames = res.poses.length;
  S.fps = res.fps;
  S.frame = 0;
  $('scrub').max = String(Math.max(0, S.nFrames - 1));
  timeline.frames = S.nFrames;
  timeline.recognition = null;
  timeline.cycles = null;
  timeline.range = null;
  timeline.idleText = 'reconstructed 2D input: no recognition or footfalls';
  timeline.redraw();
  $('view2d').hidden = false;
  resize();
  if (viewArrow) scene.remove(viewArrow);
  if (res.view) {
    const a = (res.view.azimuth * Math.PI) / 180, e = (res.view.elevation * Math.PI) / 180;
    const d = new THREE.Vector3(Math.cos(e) * Math.cos(a), Math.cos(e) * Math.sin(a), Math.sin(e));
    // The estimated camera: an arrow from its direction toward the withers.
    const withers = new THREE.Vector3(0, 0, -minZ * MM);
    viewArrow = new THREE.ArrowHelper(d.clone().negate(), d.clone().multiplyScalar(3).add(withers), 2.2, 0xc0392b, 0.25, 0.12);
    scene.add(viewArrow);
  }
  {
    camera.position.set(1.2, -5.5, 2.0);
    controls.target.set(0, 0, 0.8);
    controls.update();
  }
  const v = res.view ? `azimuth ${res.view.azimuth.toFixed(1)}°, elevation ${res.view.elevation.toFixed(1)}°` : 'no view';
  $('recon-info').textContent = `${res.source}: ${res.reconstructed} of ${res.frames} frames reconstructed; estimated view ${v} (red arrow: the camera)`;
  $('recon-info').dataset.reconstructed = String(res.reconstructed);
  setStatus(`reconstruction of ${res.source}; pick a trial to leave it`);
  showFrame();
}

function leaveRecon() {
  if (S.mode !== 'recon') return;
  S.mode = 'trial';
  S.recon = null;
  $('view2d').hidden = true;
  if (viewArrow) scene.remove(viewArrow);
  viewArrow = null;
  camera.position.set(1.2, -5.5, 2.0);
  controls.target.set(0, 0, 0.9);
  controls.update();
  resize();
}

function showReconFrame() {
  const f = currentFrame();
  const res = S.recon;
  figure.set(S.reconData, f * res.markers.length * 3);
  $('frame').textContent = `frame ${f} / ${S.nFrames - 1}${res.poses[f].valid ? '' : ' (not reconstructed)'}`;
  $('frame').dataset.frame = String(f);
  $('scrub').value = String(f);
  timeline.cursor = f;
  draw2d(f);
}

// The 2D input: every tracked point (image pixels, y down) and, larger, the five points the
// reconstruction uses (head, hooves) with the trunk points.
function draw2d(f) {
  const c = $('view2d');
  if (c.width !== c.clientWidth || c.height !== c.clientHeight) {
    c.width = c.clientWidth;
    c.height = c.clientHeight;
  }
  const g = c.getContext('2d');
  const res = S.recon;
  g.fillStyle = '#fff';
  g.fillRect(0, 0, c.width, c.height);
  const tr = res.track.frames[f] || [];
  const xs = [], ys = [];
  for (const row of res.track.frames) for (let i = 0; i < row.length; i += 2) if (row[i] !== null) { xs.push(row[i]); ys.push(row[i + 1]); }
  if (!xs.length) return;
  const x0 = Math.min(...xs), x1 = Math.max(...xs), y0 = Math.min(...ys), y1 = Math.max(...ys);
  const s = Math.min((c.width - 40) / Math.max(1, x1 - x0), (c.height - 40) / Math.max(1, y1 - y0));
  const px = (x) => 20 + (x - x0) * s, py = (y) => 20 + (y - y0) * s;
  g.font = '10px system-ui, sans-serif';
  for (let i = 0; i < tr.length; i += 2) {
    if (tr[i] === null) continue;
    g.fillStyle = '#2b4c9a';
    g.beginPath();
    g.arc(px(tr[i]), py(tr[i + 1]), 3, 0, 2 * Math.PI);
    g.fill();
    g.fillStyle = '#7a8296';
    g.fillText(res.track.points[i / 2], px(tr[i]) + 4, py(tr[i + 1]) - 3);
  }
  g.fillStyle = '#1d2330';
  g.fillText(`2D input (${res.track.points.length} tracked points, pixels), frame ${f}`, 8, 12);
}

// ---- test and measurement hooks (the browser test reads them) ----
window.qm = {
  state: S,
  stats,
  loadTrial,
  searchPose,
  ghosts: () => ghosts.filter((g) => g.group.visible).length,
  // Renders once and counts the pixels that differ from the background and the distinct
  // colours, read back in the same task (the drawing buffer is not preserved).
  pixels() {
    renderer.render(scene, camera);
    const gl = renderer.getContext();
    const w = gl.drawingBufferWidth, h = gl.drawingBufferHeight;
    const buf = new Uint8Array(w * h * 4);
    gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, buf);
    const bg = [0xf7, 0xf8, 0xfb];
    let differ = 0;
    const colours = new Set();
    for (let i = 0; i < buf.length; i += 4) {
      if (Math.abs(buf[i] - bg[0]) + Math.abs(buf[i + 1] - bg[1]) + Math.abs(buf[i + 2] - bg[2]) > 24) differ++;
      if (colours.size < 4096) colours.add((buf[i] << 16) | (buf[i + 1] << 8) | buf[i + 2]);
    }
    return { width: w, height: h, differ, colours: colours.size };
  },
};

resize();
requestAnimationFrame(animate);
loadTrialList().then(() => {
  const first = allTrials[0];
  if (first) return loadTrial(first.id);
  return null;
}).catch((e) => setStatus(e.message));
