// Shared helpers of the browser and load tests: paths handed in by CTest, a synthetic
// database, and `quadmotion serve` started on a free loopback port.
import { spawn, execFileSync } from 'node:child_process';
import { createRequire } from 'node:module';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';

export const CLI = process.env.QUADMOTION_CLI;
export const WEB = process.env.QUADMOTION_WEB;          // the source web/ folder (node_modules)
export const SHARED = process.env.QUADMOTION_SHARED_DATA;
export const OUT = process.env.QUADMOTION_TEST_OUT || os.tmpdir();  // screenshots, results
export const CHROMIUM = process.env.QUADMOTION_CHROMIUM || '/usr/bin/chromium';

if (!CLI || !WEB) throw new Error('run through ctest: QUADMOTION_CLI and QUADMOTION_WEB must be set');

// playwright-core from web/node_modules (installed by the build's `npm ci`).
export async function playwright() {
  const require = createRequire(path.join(WEB, 'package.json'));
  let where;
  try {
    where = require.resolve('playwright-core');
  } catch (e) {
    throw new Error(`playwright-core is not installed in ${WEB}/node_modules: build the viewer ` +
      `(cmake --build build --target viewer runs npm ci)`);
  }
  return (await import(where)).default;
}

export function requireChromium() {
  if (!fs.existsSync(CHROMIUM)) {
    throw new Error(`Chromium not found at ${CHROMIUM}: the browser tests need Debian's chromium ` +
      `(apt-get install chromium, or bash scripts/install-deps.sh); set QUADMOTION_CHROMIUM for another path`);
  }
}

export function tempDir(name) {
  return fs.mkdtempSync(path.join(os.tmpdir(), `quadmotion-${name}-`));
}

// `quadmotion synth` with the given options; returns the database path.
export function synthDb(dir, args = []) {
  const db = path.join(dir, 'db.qmdb');
  execFileSync(CLI, ['synth', '-o', db, '--force', ...args], { stdio: ['ignore', 'ignore', 'inherit'] });
  return db;
}

// Starts `quadmotion serve DB --port 0 ...` and resolves with {url, proc, stderr()} once it
// printed its URL.
export function startServer(db, extra = []) {
  return new Promise((resolve, reject) => {
    const proc = spawn(CLI, ['serve', db, '--port', '0', ...extra], { stdio: ['ignore', 'pipe', 'pipe'] });
    let out = '', err = '';
    const timer = setTimeout(() => { proc.kill('SIGKILL'); reject(new Error(`serve did not start in 60 s: ${err}`)); }, 60000);
    proc.stdout.on('data', (d) => {
      out += d;
      const m = out.match(/http:\/\/[^\s]+\//);
      if (m) { clearTimeout(timer); resolve({ url: m[0], proc, stderr: () => err }); }
    });
    proc.stderr.on('data', (d) => { err += d; });
    proc.on('exit', (code) => { clearTimeout(timer); reject(new Error(`serve exited with ${code}: ${err}`)); });
  });
}

// Sends `signal` and resolves with the exit code (rejects after 10 s).
export function stopServer(server, signal = 'SIGTERM') {
  return new Promise((resolve, reject) => {
    if (server.proc.exitCode !== null) { resolve(server.proc.exitCode); return; }
    const timer = setTimeout(() => { server.proc.kill('SIGKILL'); reject(new Error(`serve did not stop on ${signal} in 10 s`)); }, 10000);
    server.proc.removeAllListeners('exit');
    server.proc.on('exit', (code, sig) => { clearTimeout(timer); resolve(code === null ? sig : code); });
    server.proc.kill(signal);
  });
}

export function rssKb(pid) {
  const status = fs.readFileSync(`/proc/${pid}/status`, 'utf8');
  return Number(status.match(/VmRSS:\s+(\d+)/)[1]);
}
