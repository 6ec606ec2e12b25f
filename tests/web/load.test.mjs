// Load test of `quadmotion serve` on loopback, bounded in count and time: 16 concurrent
// keep-alive clients send 20,000 mixed requests (binary trial frames, pose kNN, LNG motion
// search) to a server on the default synthetic database (36,000 frames, as `quadmotion demo`
// makes it). Zero errors; p50/p99 latency per route printed and written to
// $QUADMOTION_TEST_OUT/load-test.json; the server's resident memory after the run within
// 10% (+16 MB) of that after the warm-up; clients that disconnect mid-response (and one
// that never finishes its request) disturb nobody; SIGINT stops the server with exit code 0.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import http from 'node:http';
import net from 'node:net';
import fs from 'node:fs';
import path from 'node:path';
import { OUT, tempDir, synthDb, startServer, stopServer, rssKb } from './support.mjs';

const CLIENTS = 16;
const REQUESTS = Number(process.env.QUADMOTION_LOAD_REQUESTS || 20000);
const WARMUP = 1000;
const DEADLINE_MS = 240000;

// A tiny deterministic generator, so every run sends the same requests.
function rng(seed) {
  let s = seed >>> 0;
  return () => { s = (s * 1664525 + 1013904223) >>> 0; return s / 4294967296; };
}

function request(agent, base, route) {
  return new Promise((resolve) => {
    const t0 = process.hrtime.bigint();
    const req = http.get(`${base}${route.path}`, { agent }, (res) => {
      let bytes = 0;
      res.on('data', (d) => { bytes += d.length; });
      res.on('end', () => resolve({ status: res.statusCode, bytes, ms: Number(process.hrtime.bigint() - t0) / 1e6 }));
      res.on('error', (e) => resolve({ status: -1, error: String(e), ms: 0 }));
    });
    req.on('error', (e) => resolve({ status: -1, error: String(e), ms: 0 }));
    req.setTimeout(30000, () => req.destroy(new Error('timeout')));
  });
}

// A client that asks for a large JSON answer and hangs up after the first bytes.
function rudeClient(port, path) {
  return new Promise((resolve) => {
    const s = net.connect(port, '127.0.0.1', () => s.write(`GET ${path} HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n`));
    s.once('data', () => { s.destroy(); resolve(true); });
    s.on('error', () => resolve(false));
    setTimeout(() => { s.destroy(); resolve(false); }, 20000);
  });
}

function percentile(sorted, p) {
  return sorted[Math.min(sorted.length - 1, Math.floor((p / 100) * sorted.length))];
}

test('16 clients, 20,000 mixed requests: no errors, flat memory, clean SIGINT', { timeout: DEADLINE_MS + 60000 }, async () => {
  const started = Date.now();
  const db = synthDb(tempDir('load'));  // the default: 5 horses x walk, trot x 3 trials x 10 s at 120 Hz
  const server = await startServer(db, ['--threads', '32']);
  const base = server.url.replace(/\/$/, '');
  const port = Number(new URL(server.url).port);
  const trials = (await (await fetch(`${base}/api/trials`)).json()).trials;
  assert.equal(trials.reduce((s, t) => s + t.frames, 0), 36000);

  const next = rng(16);
  const pick = (a) => a[Math.floor(next() * a.length)];
  const routes = [];
  for (let i = 0; i < REQUESTS + WARMUP; ++i) {
    const t = pick(trials);
    const u = next();
    if (u < 0.4) routes.push({ name: 'frames (f32)', path: `/api/trials/${t.id}/frames?format=f32` });
    else if (u < 0.85) {
      routes.push({ name: 'pose search (k 16)', path: `/api/search/pose?trial=${t.id}&frame=${Math.floor(next() * t.frames)}&k=16&exclude=same-trial` });
    } else {
      const first = Math.floor(next() * (t.frames - 60));
      routes.push({ name: 'motion search (60 frames, k 64)', path: `/api/search/motion?trial=${t.id}&first=${first}&last=${first + 59}&k=64&top=5&exclude=same-trial` });
    }
  }

  const agent = new http.Agent({ keepAlive: true, maxSockets: CLIENTS });
  const results = [];
  let cursor = 0;
  async function client(list, sink) {
    while (cursor < list.length && Date.now() - started < DEADLINE_MS) {
      const route = list[cursor++];
      const r = await request(agent, base, route);
      sink.push({ route: route.name, ...r });
    }
  }
  // Warm-up (first requests page the code and data in), then the measured run.
  const warm = [];
  await Promise.all(Array.from({ length: CLIENTS }, () => client(routes.slice(0, WARMUP), warm)));
  const rssWarm = rssKb(server.proc.pid);
  const measured = routes.slice(WARMUP);
  cursor = 0;
  // Rude clients during the run: 40 hang-ups mid-response and one never-finished request.
  const half = net.connect(port, '127.0.0.1', () => half.write('POST /api/search/pose HTTP/1.1\r\nHost: x\r\nContent-Length: 100\r\n\r\n{"fe'));
  half.on('error', () => {});
  const rude = [];
  const t0 = Date.now();
  const clients = Array.from({ length: CLIENTS }, () => client(measured, results));
  for (let i = 0; i < 40; ++i) rude.push(rudeClient(port, `/api/trials/${trials[i % trials.length].id}/frames?format=json`));
  await Promise.all(clients);
  const seconds = (Date.now() - t0) / 1000;
  await Promise.all(rude);
  half.destroy();
  const rssEnd = rssKb(server.proc.pid);
  agent.destroy();

  const errors = results.filter((r) => r.status !== 200);
  const byRoute = {};
  for (const r of results) (byRoute[r.route] ||= []).push(r.ms);
  const table = {};
  for (const [name, ms] of Object.entries(byRoute)) {
    ms.sort((a, b) => a - b);
    table[name] = { requests: ms.length, p50_ms: percentile(ms, 50), p99_ms: percentile(ms, 99), max_ms: ms[ms.length - 1] };
  }
  const summary = { requests: results.length, clients: CLIENTS, seconds, requests_per_second: results.length / seconds,
    errors: errors.length, rss_after_warmup_kb: rssWarm, rss_after_run_kb: rssEnd, routes: table };
  fs.mkdirSync(OUT, { recursive: true });
  fs.writeFileSync(path.join(OUT, 'load-test.json'), JSON.stringify(summary, null, 2));
  console.log(`# ${results.length} requests from ${CLIENTS} clients in ${seconds.toFixed(1)} s (${summary.requests_per_second.toFixed(0)}/s), ${errors.length} errors`);
  console.log('# | route | requests | p50 ms | p99 ms | max ms |');
  for (const [name, r] of Object.entries(table))
    console.log(`# | ${name} | ${r.requests} | ${r.p50_ms.toFixed(2)} | ${r.p99_ms.toFixed(2)} | ${r.max_ms.toFixed(1)} |`);
  console.log(`# server RSS: ${(rssWarm / 1024).toFixed(1)} MB after warm-up, ${(rssEnd / 1024).toFixed(1)} MB after the run`);

  assert.equal(results.length, REQUESTS, `all requests sent within ${DEADLINE_MS / 1000} s`);
  assert.deepEqual(errors.slice(0, 3), [], `${errors.length} failed requests`);
  assert.ok(rssEnd <= rssWarm * 1.1 + 16384, `memory flat: ${rssWarm} kB -> ${rssEnd} kB`);
  // The server still answers after the hang-ups.
  assert.equal((await fetch(`${base}/api/info`)).status, 200);
  const code = await stopServer(server, 'SIGINT');
  assert.equal(code, 0, `exit code on SIGINT; stderr: ${server.stderr()}`);
  assert.match(server.stderr(), /stopped \(SIGINT\)/);
});
