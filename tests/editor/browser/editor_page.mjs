// Drives the design editor's page (`crdbrd edit`) in a real browser (Debian's chromium, headless,
// WebGL through SwiftShader, driven by playwright-core) the way a maker would, with the real mouse
// and keyboard: wait for the first plan; click "Add plane" and click on the mesh; drag the new
// plane's handle; undo (Ctrl+Z: the plane list and the totals are back to before the drag), redo
// and undo again; delete the plane (the totals are back to the start); save. A screenshot after
// each stage; the first one is checked for boards actually drawn by WebGL.
//
//   node editor_page.mjs --url http://127.0.0.1:PORT/ --out DIR [--timeout-s 240]
//   CRDBRD_EDITOR_README_SHOT=docs/images/editor.png: also writes the README's picture (1280x800,
//   the elephant's pieces with the added plane selected).
//
// What it relies on in the page (cli/editor/web/): the buttons #add (then a click on the mesh),
// #delete and #save; Ctrl+Z / Ctrl+Shift+Z; the read-only hook window.crdbrdEditor (revision,
// totals, planes, selected, options, firstPlane, saved, idle(), meshScreenPoint(),
// handleScreenPosition()) only to read the state and to find where to click.
//
// Prints one JSON line: {ok, failures: [...], totals, options, first_plane, saved, stages,
// screenshots, console_errors, drag}. Exit code 0 when every check held, 1 otherwise.
import { chromium } from 'playwright-core';
import fs from 'node:fs';
import path from 'node:path';

function args(argv) {
  const a = { timeout: 240 };
  for (let i = 2; i < argv.length; i++) {
    const k = argv[i], v = argv[i + 1];
    if (k === '--url') a.url = v, i++;
    else if (k === '--out') a.out = v, i++;
    else if (k === '--timeout-s') a.timeout = Number(v), i++;
    else throw new Error(`unknown argument ${k}`);
  }
  if (!a.url || !a.out) throw new Error('usage: --url URL --out DIR [--timeout-s S]');
  return a;
}

const a = args(process.argv);
fs.mkdirSync(a.out, { recursive: true });
const result = { ok: false, failures: [], stages: {}, screenshots: [], console_errors: [], drag: {} };
const check = (cond, what) => {
  if (!cond) result.failures.push(what);
  return cond;
};
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  headless: true,
  // No GPU here: WebGL on ANGLE's software renderer.
  args: ['--no-sandbox', '--disable-dev-shm-usage', '--disable-background-networking', '--use-gl=angle',
    '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist'],
});
try {
  const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
  page.setDefaultTimeout(a.timeout * 1000);
  page.on('console', (m) => {
    if (m.type() === 'error' && !m.text().startsWith('Failed to load resource')) result.console_errors.push(m.text());
  });
  // Failed requests but the favicon and the stale answers (409) the page is built to drop.
  page.on('response', (r) => {
    if (r.status() >= 400 && r.status() !== 409 && !r.url().endsWith('/favicon.ico')) result.console_errors.push(`${r.status()} ${r.url()}`);
  });
  page.on('pageerror', (e) => result.console_errors.push(String(e)));
  let planRequests = 0;
  page.on('request', (r) => r.url().endsWith('/api/plan') && planRequests++);

  const hook = (f, arg) => page.evaluate(f, arg);
  const state = () => hook(() => {
    const e = window.crdbrdEditor;
    return { revision: e.revision, sent: e.sentRevision, totals: e.totals, planes: e.planes, selected: e.selected, error: e.error };
  });
  // No plan in flight or pending, and two frames drawn.
  const settle = async () => {
    await hook(() => window.crdbrdEditor.idle());
    await hook(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
    return state();
  };
  const shot = async (name) => {
    const file = path.join(a.out, name);
    await page.screenshot({ path: file });
    result.screenshots.push(file);
    return file;
  };
  const geometry = (s) => s.planes.map((p) => ({ normal: p.normal, offset: p.offset }));
  const same = (x, y) => JSON.stringify(x) === JSON.stringify(y);
  const totalsText = (t) => t && `${t.pieces} pieces, ${t.inserted_area_mm2.toFixed(1)} mm²`;

  // 1. The page, the mesh and the first plan.
  await page.goto(a.url);
  await page.waitForFunction(() => window.crdbrdEditor && window.crdbrdEditor.ready && window.crdbrdEditor.revision >= 1);
  const s0 = await settle();
  result.stages.start = { totals: s0.totals, planes: s0.planes.length };
  check(s0.totals && s0.totals.pieces > 0, `the first plan has no pieces: ${JSON.stringify(s0)}`);
  await shot('1-start.png');
  // The boards are drawn: the view shows many warm (cardboard) pixels, not only the grey mesh.
  const png = await page.screenshot({ clip: { x: 0, y: 0, width: 880, height: 760 } });
  result.stages.start.board_pixels = await hook(async (b64) => {
    const img = new Image();
    img.src = `data:image/png;base64,${b64}`;
    await img.decode();
    const c = document.createElement('canvas');
    c.width = img.width, c.height = img.height;
    const g = c.getContext('2d');
    g.drawImage(img, 0, 0);
    const d = g.getImageData(0, 0, c.width, c.height).data;
    let warm = 0;
    for (let i = 0; i < d.length; i += 4) if (d[i] > d[i + 2] + 40 && d[i + 1] > d[i + 2] + 10) warm++;
    return warm / (d.length / 4);
  }, png.toString('base64'));
  check(result.stages.start.board_pixels > 0.01, `the 3D view shows no boards (${result.stages.start.board_pixels} of the pixels are cardboard-coloured): WebGL?`);

  // 2. Add a plane: the button, then a real click where the mesh is.
  await page.click('#add');
  await page.selectOption('#add-mode', 'x');
  const at = await hook(() => window.crdbrdEditor.meshScreenPoint());
  if (!check(at, 'no point of the mesh on the screen')) throw new Error('cannot add a plane');
  await page.mouse.move(at.x, at.y);
  await page.mouse.click(at.x, at.y);
  await page.waitForFunction((n) => window.crdbrdEditor.planes.length === n + 1, s0.planes.length);
  const s1 = await settle();
  result.stages.added = { totals: s1.totals, plane: s1.planes[s1.planes.length - 1] };
  check(s1.selected === s0.planes.length, `the new plane is not selected (${s1.selected})`);
  check(s1.revision > s0.revision && s1.revision === s1.sent, `no re-plan after adding: ${s1.revision}/${s1.sent}`);
  check(!s1.error, `error after adding: ${s1.error}`);
  await shot('2-added.png');

  // 3. Drag the handle with the real mouse, in small steps, along the normal's screen image.
  const h = await hook(() => window.crdbrdEditor.handleScreenPosition());
  if (!check(h, 'no handle on the screen for the selected plane')) throw new Error('cannot drag');
  const dist = 60, steps = 20;
  const before = planRequests;
  await page.mouse.move(h.x, h.y);
  await page.mouse.down();
  for (let i = 1; i <= steps; i++) {
    await page.mouse.move(h.x - (h.nx * dist * i) / steps, h.y - (h.ny * dist * i) / steps);
    await page.waitForTimeout(15);
  }
  await page.mouse.up();
  const s2 = await settle();
  result.drag = { moves: steps, plan_requests: planRequests - before };
  const moved = s2.planes[s1.selected];
  result.stages.dragged = { totals: s2.totals, plane: moved };
  check(moved && Math.abs(moved.offset - s1.planes[s1.selected].offset) > 1,
    `the drag did not move the plane: ${JSON.stringify(moved)} was ${JSON.stringify(s1.planes[s1.selected])}`);
  check(s2.revision === s2.sent, `the newest drag position is not the plan shown: ${s2.revision}/${s2.sent}`);
  check(same(s2.totals ? s2.planes.map((p) => !!p.stats) : [], s2.planes.map(() => true)), 'plane numbers missing after the drag');
  await shot('3-dragged.png');

  // 4. Undo (Ctrl+Z): the planes and the totals are those of before the drag; redo and undo again.
  await page.keyboard.press('Control+z');
  const s3 = await settle();
  check(same(geometry(s3), geometry(s1)), `undo: planes ${JSON.stringify(geometry(s3))} not those before the drag`);
  check(same(s3.totals, s1.totals), `undo: totals ${totalsText(s3.totals)}, before the drag ${totalsText(s1.totals)}`);
  await page.keyboard.press('Control+Shift+z');
  const s3r = await settle();
  check(same(geometry(s3r), geometry(s2)), 'redo: planes not those after the drag');
  check(same(s3r.totals, s2.totals), `redo: totals ${totalsText(s3r.totals)}, after the drag ${totalsText(s2.totals)}`);
  await page.keyboard.press('Control+z');
  const s4 = await settle();
  check(same(geometry(s4), geometry(s1)) && same(s4.totals, s1.totals), 'the second undo is not back before the drag');
  result.stages.undone = { totals: s4.totals };
  await shot('4-undone.png');
  if (process.env.CRDBRD_EDITOR_README_SHOT) {
    const file = process.env.CRDBRD_EDITOR_README_SHOT;
    fs.mkdirSync(path.dirname(file), { recursive: true });
    await page.screenshot({ path: file });
    result.readme_shot = file;
  }

  // 5. Delete the selected plane (the button): back to the start.
  check(s4.selected === s0.planes.length, `the added plane is no longer selected (${s4.selected})`);
  await page.click('#delete');
  await page.waitForFunction((n) => window.crdbrdEditor.planes.length === n, s0.planes.length);
  const s5 = await settle();
  check(same(geometry(s5), geometry(s0)), 'delete: the planes are not those of the start');
  check(same(s5.totals, s0.totals), `delete: totals ${totalsText(s5.totals)}, at the start ${totalsText(s0.totals)}`);
  result.stages.deleted = { totals: s5.totals };
  await shot('5-deleted.png');

  // 6. Save.
  await page.click('#save');
  await page.waitForFunction(() => window.crdbrdEditor.saved || /save:/.test(window.crdbrdEditor.error));
  const end = await hook(() => {
    const e = window.crdbrdEditor;
    return { saved: e.saved, totals: e.totals, options: e.options, first_plane: e.firstPlane, error: e.error };
  });
  check(end.saved, `save failed: ${end.error}`);
  await page.waitForSelector('#saved:not([hidden])');
  await shot('6-saved.png');
  result.totals = end.totals;
  result.saved = end.saved;
  result.options = end.options;
  result.first_plane = end.first_plane;
  check(end.saved && end.saved.pieces === end.totals.pieces, 'the saved design is not the one shown');
  check(!result.console_errors.length, `console errors: ${result.console_errors.join('; ')}`);
  result.ok = result.failures.length === 0;
} catch (e) {
  result.failures.push(String(e));
  result.error = String(e);
} finally {
  await browser.close();
}
console.log(JSON.stringify(result));
process.exit(result.ok ? 0 : 1);
