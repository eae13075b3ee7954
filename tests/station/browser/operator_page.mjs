// Drives the station's operator page in a real browser (Debian's chromium, headless, through
// playwright-core) the way an operator would: open the page, wait for the job to be ready, click
// its Start button, watch the live progress until the cut is done, take screenshots.
//
//   node operator_page.mjs --url http://127.0.0.1:PORT/ --job ID --out DIR [--token TOKEN]
//                          [--timeout-s 120]   (a station that requires its token: --token)
//
// What it relies on in the page (cli/station/src/page.cpp): the queue is the table #jobs, a job's
// row has its id in the first cell and its state in td.state; its buttons carry data-job and
// data-action="start|pause|resume|abort" (start asks for confirmation: accepted here, as the
// operator would); the machines are rows of #machines, each with a <canvas> for the cut path.
//
// Prints one JSON line: {ok, states: [...], screenshots: [...], progress_seen, console_errors}.
// Exit code 0 when the job reached "done" after the click, 1 otherwise.
import { chromium } from 'playwright-core';
import fs from 'node:fs';
import path from 'node:path';

function args(argv) {
  const a = { timeout: 120 };
  for (let i = 2; i < argv.length; i++) {
    const k = argv[i], v = argv[i + 1];
    if (k === '--url') a.url = v, i++;
    else if (k === '--job') a.job = v, i++;
    else if (k === '--out') a.out = v, i++;
    else if (k === '--token') a.token = v, i++;
    else if (k === '--timeout-s') a.timeout = Number(v), i++;
    else throw new Error(`unknown argument ${k}`);
  }
  if (!a.url || !a.job || !a.out) throw new Error('usage: --url URL --job ID --out DIR [--token T]');
  return a;
}

const a = args(process.argv);
fs.mkdirSync(a.out, { recursive: true });
const result = { ok: false, states: [], screenshots: [], progress_seen: false, console_errors: [] };
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  headless: true,
  args: ['--no-sandbox', '--disable-gpu', '--disable-dev-shm-usage'],
});
try {
  const page = await browser.newPage({ viewport: { width: 1280, height: 900 } });
  // Script errors, and failed requests (by URL: the browser's own favicon request is not the page's).
  page.on('console', (m) => {
    if (m.type() === 'error' && !m.text().startsWith('Failed to load resource')) result.console_errors.push(m.text());
  });
  page.on('response', (r) => {
    if (r.status() >= 400 && !r.url().endsWith('/favicon.ico')) result.console_errors.push(`${r.status()} ${r.url()}`);
  });
  page.on('pageerror', (e) => result.console_errors.push(String(e)));
  page.on('dialog', (d) => d.accept());
  await page.goto(a.url + (a.token ? `?token=${encodeURIComponent(a.token)}` : ''));
  const job = page.locator('#jobs tbody tr').filter({ has: page.locator('td:first-child', { hasText: new RegExp(`^${a.job}$`) }) });
  const deadline = Date.now() + a.timeout * 1000;
  const shot = async (name) => {
    const file = path.join(a.out, name);
    await page.screenshot({ path: file, fullPage: true });
    result.screenshots.push(file);
  };
  const state = async () => {
    if (!(await job.count())) return null;
    // The state cell holds the state and, below it, the job's message.
    const text = await job.first().locator('td.state').evaluate((td) => td.firstChild ? td.firstChild.textContent : '');
    return text.trim();
  };
  const note = (s) => { if (s && result.states[result.states.length - 1] !== s) result.states.push(s); };
  // The machines are listed, the job shows up and becomes ready (it must not start by itself).
  await page.locator('#machines tbody tr').first().waitFor({ timeout: a.timeout * 1000 });
  while (Date.now() < deadline) {
    const s = await state();
    note(s);
    if (s === 'ready') break;
    if (s === 'failed') throw new Error('job failed before start');
    await page.waitForTimeout(200);
  }
  await shot('1-ready.png');
  await page.locator(`button[data-job="${a.job}"][data-action="start"]`).click();
  while (Date.now() < deadline) {
    const s = await state();
    note(s);
    if (s === 'cutting' && !result.progress_seen) {
      // Live progress: the machine's progress bar moves and its canvas shows the cut path so far.
      await page.waitForTimeout(1500);
      result.progress_seen = await page.evaluate(() => {
        const bars = [...document.querySelectorAll('#machines progress')].map((b) => Number(b.value));
        const drawn = [...document.querySelectorAll('#machines canvas')].some((c) => {
          const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
          // The cut so far is drawn red over the sheet's program in grey.
          for (let i = 0; i < d.length; i += 4) if (d[i + 3] > 0 && d[i] > 150 && d[i + 1] < 100 && d[i + 2] < 100) return true;
          return false;
        });
        return bars.some((v) => v > 0) && drawn;
      });
      await shot('2-cutting.png');
    }
    if (['done', 'failed', 'aborted', 'interrupted'].includes(s)) break;
    await page.waitForTimeout(200);
  }
  await shot('3-end.png');
  result.ok = result.states[result.states.length - 1] === 'done';
} catch (e) {
  result.error = String(e);
} finally {
  await browser.close();
}
console.log(JSON.stringify(result));
process.exit(result.ok ? 0 : 1);
