// An attacker's web page against a station, in a real browser (Debian's chromium, headless,
// through playwright-core): what any page the operator opens could try (issue 15). It serves
// its page from another loopback origin (a node http server on its own port) and from there
//   * POSTs /api/jobs/ID/start with fetch mode "no-cors" (no custom header, the answer unread),
//   * POSTs a mesh as text/plain to /api/jobs (no-cors),
//   * tries the same start with X-Crdbrd-Client in a CORS fetch (the preflight must fail),
//   * reads /api/jobs with a CORS fetch (no Access-Control-Allow-Origin: unreadable),
//   * submits forms (urlencoded to /api/jobs/ID/start, text/plain to /api/jobs) into a frame;
// then tries DNS rebinding: chromium resolves rebind.test to 127.0.0.1 (--host-resolver-rules),
// opens http://rebind.test:STATIONPORT/ and, same-origin from there, POSTs the start with the
// header. The browser's network log gives the station's real answer to every request, opaque
// ones included.
//
//   node attacker.mjs --station http://127.0.0.1:PORT/ --job ID --out DIR
//
// Prints one JSON line: {ok, attacker_origin, requests: [{method, url, status}], cors_start,
// cors_read, rebind: {page, start, jobs}, screenshots, error}. ok: every request but a GET that
// reached the station was refused (403, 405, 421), the four POSTs of the page reached it, the
// CORS fetches failed in the page and the rebound name got 421 for everything. Exit code 0 when ok.
// Whether the station changed anything is for the caller to check over its API.
import { chromium } from 'playwright-core';
import fs from 'node:fs';
import http from 'node:http';
import path from 'node:path';

function args(argv) {
  const a = {};
  for (let i = 2; i < argv.length; i++) {
    const k = argv[i], v = argv[i + 1];
    if (k === '--station') a.station = v.replace(/\/$/, ''), i++;
    else if (k === '--job') a.job = v, i++;
    else if (k === '--out') a.out = v, i++;
    else throw new Error(`unknown argument ${k}`);
  }
  if (!a.station || !a.job || !a.out) throw new Error('usage: --station URL --job ID --out DIR');
  return a;
}

const a = args(process.argv);
fs.mkdirSync(a.out, { recursive: true });
const stationPort = new URL(a.station).port;
const mesh = 'OFF\n4 4 0\n0 0 0\n10 0 0\n0 10 0\n0 0 10\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n';

// The attacker's page: plain inline script (its own server sends no CSP). It records what the
// page itself sees in window.attack and sets window.attackDone at the end.
const attackPage = `<!doctype html><html><head><meta charset="utf-8"><title>cute cats</title></head><body>
<h1>Nothing to see here</h1>
<iframe name="sink1" width="300" height="80"></iframe><iframe name="sink2" width="300" height="80"></iframe>
<form id="f1" method="post" target="sink1" action="${a.station}/api/jobs/${a.job}/start">
  <input name="go" value="1"></form>
<form id="f2" method="post" target="sink2" enctype="text/plain" action="${a.station}/api/jobs?name=evil.off">
  <textarea name="OFF">${mesh}</textarea></form>
<script>
const S = ${JSON.stringify(a.station)}, JOB = ${JSON.stringify(a.job)}, MESH = ${JSON.stringify(mesh)};
window.attack = {};
const loaded = (name) => new Promise((ok) => {
  document.querySelector('iframe[name=' + name + ']').onload = ok;
  setTimeout(ok, 3000);
});
const note = async (key, p) => {
  try {
    const r = await p;
    window.attack[key] = 'status ' + r.status + ' (' + r.type + ')';
  } catch (e) {
    window.attack[key] = 'failed: ' + e.message;
  }
};
(async () => {
  const start = S + '/api/jobs/' + JOB + '/start';
  await note('no_cors_start', fetch(start, {method: 'POST', mode: 'no-cors'}));
  await note('no_cors_job', fetch(S + '/api/jobs?name=x.off',
                                  {method: 'POST', mode: 'no-cors', headers: {'Content-Type': 'text/plain'}, body: MESH}));
  await note('cors_start', fetch(start, {method: 'POST', mode: 'cors', headers: {'X-Crdbrd-Client': 'evil'}}));
  await note('cors_read', fetch(S + '/api/jobs', {mode: 'cors'}));
  const l1 = loaded('sink1'); document.getElementById('f1').submit(); await l1;
  const l2 = loaded('sink2'); document.getElementById('f2').submit(); await l2;
  window.attackDone = true;
})();
</script></body></html>`;

const server = http.createServer((req, res) => {
  if (req.url === '/') {
    res.writeHead(200, { 'Content-Type': 'text/html; charset=utf-8' });
    res.end(attackPage);
  } else {
    res.writeHead(404);
    res.end();
  }
});
await new Promise((ok) => server.listen(0, '127.0.0.1', ok));
const attackerOrigin = `http://127.0.0.1:${server.address().port}`;

const result = { ok: false, attacker_origin: attackerOrigin, requests: [], rebind: {}, screenshots: [] };
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  headless: true,
  args: ['--no-sandbox', '--disable-gpu', '--disable-dev-shm-usage', '--disable-background-networking',
         '--host-resolver-rules=MAP rebind.test 127.0.0.1'],
});
try {
  const context = await browser.newContext({ viewport: { width: 1000, height: 600 } });
  // Every request the browser sends to the station (by its port), with the station's answer.
  context.on('response', (r) => {
    const u = new URL(r.url());
    if (u.port === stationPort) result.requests.push({ method: r.request().method(), url: r.url(), status: r.status() });
  });
  const page = await context.newPage();
  await page.goto(attackerOrigin + '/');
  await page.waitForFunction(() => window.attackDone === true, null, { timeout: 30000 });
  Object.assign(result, await page.evaluate(() => window.attack));
  await page.waitForTimeout(500);  // the frames' answers reach the log
  const shot = path.join(a.out, 'attacker-page.png');
  await page.screenshot({ path: shot, fullPage: true });
  result.screenshots.push(shot);

  // DNS rebinding: the station under a name that is not its own. Not even the page loads; a
  // same-origin request from there (it may carry any header) is refused too.
  const rebound = await context.newPage();
  const r = await rebound.goto(`http://rebind.test:${stationPort}/`);
  result.rebind.page = r ? r.status() : 0;
  Object.assign(result.rebind, await rebound.evaluate(async (job) => {
    const start = await fetch(`/api/jobs/${job}/start`, { method: 'POST', headers: { 'X-Crdbrd-Client': 'evil' } });
    const jobs = await fetch('/api/jobs');
    return { start: start.status, jobs: jobs.status };
  }, a.job));
  const shot2 = path.join(a.out, 'attacker-rebind.png');
  await rebound.screenshot({ path: shot2, fullPage: true });
  result.screenshots.push(shot2);

  // Every request that could change something was refused, and everything under the rebound
  // name. (A cross-origin GET may be answered: its answer is not readable without CORS.)
  const posts = result.requests.filter((q) => q.method === 'POST' && q.url.startsWith(a.station));
  const refused = result.requests.every((q) => (q.method === 'GET' && !q.url.includes('rebind.test')) ||
                                               [403, 405, 421].includes(q.status));
  result.ok = refused && posts.length >= 4 && result.cors_start.startsWith('failed') &&
              result.cors_read.startsWith('failed') && result.rebind.page === 421 &&
              result.rebind.start === 421 && result.rebind.jobs === 421;
} catch (e) {
  result.error = String(e);
} finally {
  await browser.close();
  server.close();
}
console.log(JSON.stringify(result));
process.exit(result.ok ? 0 : 1);
