// Drives the station's operator page in a real browser (Debian's chromium, headless, through
// playwright-core) the way an operator would: open the page, wait for the job to be ready, click
// its Start button, watch the live progress, then either wait until the cut is done or pause,
// resume and abort it with the page's buttons; take screenshots.
//
//   node operator_page.mjs --url http://127.0.0.1:PORT/ --job ID --out DIR [--token TOKEN]
//                          [--steps pause,resume,abort] [--timeout-s 120]
//   (a station that requires its token: --token; --steps: the buttons clicked after the cut has
//   started, each waiting for its state: paused, cutting, aborted; without it: wait for done)
//
// What it relies on in the page (cli/station/web/): the queue is the table #jobs, a job's row has
// its id in the first cell and its state in td.state; its buttons carry data-job and
// data-action="start|pause|resume|abort" (start asks for confirmation: accepted here, as the
// operator would); the machines are rows of #machines (state in the second cell), each with a
// <canvas> for the cut path.
//
// Prints one JSON line: {ok, states: [...], machine_states: [...], screenshots: [...],
// progress_seen, console_errors}. Exit code 0 when the job reached "done" (or, with --steps
// ending in abort, "aborted") through the clicks, 1 otherwise.
import { chromium } from 'playwright-core';
import fs from 'node:fs';
import path from 'node:path';

function args(argv) {
  const a = { timeout: 120, steps: [] };
  for (let i = 2; i < argv.length; i++) {
    const k = argv[i], v = argv[i + 1];
    if (k === '--url') a.url = v, i++;
    else if (k === '--job') a.job = v, i++;
    else if (k === '--out') a.out = v, i++;
    else if (k === '--token') a.token = v, i++;
    else if (k === '--timeout-s') a.timeout = Number(v), i++;
    else if (k === '--steps') a.steps = v.split(',').filter((x) => x), i++;
    else throw new Error(`unknown argument ${k}`);
  }
  if (!a.url || !a.job || !a.out) throw new Error('usage: --url URL --job ID --out DIR [--token T] [--steps pause,resume,abort]');
  for (const s of a.steps) if (!(s in STEP_STATE)) throw new Error(`--steps: unknown step ${s} (pause, resume, abort)`);
  return a;
}

// The state each step's button leads to.
const STEP_STATE = { pause: 'paused', resume: 'cutting', abort: 'aborted' };
const a = args(process.argv);
fs.mkdirSync(a.out, { recursive: true });
const result = { ok: false, states: [], machine_states: [], screenshots: [], progress_seen: false, console_errors: [] };
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  headless: true,
  args: ['--no-sandbox', '--disable-gpu', '--disable-dev-shm-usage', '--disable-background-networking'],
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
  const machineState = async () => {
    const cell = page.locator('#machines tbody tr td:nth-child(2)').first();
    return (await cell.count()) ? (await cell.textContent()).trim() : null;
  };
  const note = async (s) => {
    if (s && result.states[result.states.length - 1] !== s) result.states.push(s);
    const m = await machineState();
    if (m && result.machine_states[result.machine_states.length - 1] !== m) result.machine_states.push(m);
  };
  // Waits until the job is in `want` (or over: done, failed, aborted, interrupted); returns the state.
  const until = async (want) => {
    while (Date.now() < deadline) {
      const s = await state();
      await note(s);
      if (s === want || ['done', 'failed', 'aborted', 'interrupted'].includes(s)) return s;
      await page.waitForTimeout(100);
    }
    return null;
  };
  // The machines are listed, the job shows up and becomes ready (it must not start by itself).
  await page.locator('#machines tbody tr').first().waitFor({ timeout: a.timeout * 1000 });
  while (Date.now() < deadline) {
    const s = await state();
    await note(s);
    if (s === 'ready') break;
    if (s === 'failed') throw new Error('job failed before start');
    await page.waitForTimeout(200);
  }
  await shot('1-ready.png');
  await page.locator(`button[data-job="${a.job}"][data-action="start"]`).click();
  while (Date.now() < deadline) {
    const s = await state();
    await note(s);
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
      if (a.steps.length) break;
    }
    if (['done', 'failed', 'aborted', 'interrupted'].includes(s)) break;
    await page.waitForTimeout(200);
  }
  // The operator's buttons during the cut, each waiting for the state it leads to.
  let expected = 'done';
  for (const [i, step] of a.steps.entries()) {
    expected = STEP_STATE[step];
    await page.locator(`button[data-job="${a.job}"][data-action="${step}"]`).click();
    const s = await until(expected);
    if (s !== expected) throw new Error(`after ${step}: job ${s}, expected ${expected}`);
    await shot(`${3 + i}-${step}.png`);
  }
  if (expected === 'aborted') {
    // The machine stops and is idle again.
    for (let t = 0; t < 100 && (await machineState()) !== 'idle'; t++) await page.waitForTimeout(100);
    await note(await state());
  }
  await shot(`${3 + a.steps.length}-end.png`);
  result.ok = result.states[result.states.length - 1] === expected;
} catch (e) {
  result.error = String(e);
} finally {
  await browser.close();
}
console.log(JSON.stringify(result));
process.exit(result.ok ? 0 : 1);
