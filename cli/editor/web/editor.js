// The design editor's page: the state (planes, first plane, options), its undo/redo history, the
// re-plan loop against the local `crdbrd edit` server (/api/plan: one request in flight and the
// newest edit pending, older answers dropped by revision), the side panel and the keyboard.
// The 3D view is view3d.js; plane arithmetic is planes.js. HTTP API: docs in cli/editor.
import { View } from './view3d.js';
import * as P from './planes.js';

const $ = (id) => document.getElementById(id);
const HISTORY_LIMIT = 300;

const state = {
  session: null,
  planes: [],                 // [{normal, offset}]
  firstPlane: -1,             // index into planes, -1: the planner chooses
  options: { thickness_mm: 3, clearance_mm: 0, min_connection_mm: 0 },
  selected: -1,
  undo: [],                   // snapshots before each edit
  redo: [],
  plan: null,                 // the /api/plan answer shown
  planPlanes: [],             // the planes that answer is for
  shownRevision: 0,
  sentRevision: 0,
  explanation: null,          // /api/explain answer for the selected plane
  error: '',
  saved: null,                // the last /api/save answer
  savedRevision: -1,
  layout: null,
  submitted: null,
  addMode: false,
  ready: false,
};
let view = null;

// ---- the server --------------------------------------------------------------------------------

/// GET (body undefined) or POST JSON; resolves to {status, ok, data} (data null when not JSON),
/// rejects only when the server cannot be reached.
async function api(path, body) {
  const init = body === undefined ? {} : {
    method: 'POST',
    headers: { 'Content-Type': 'application/json', 'X-Crdbrd-Client': 'editor' },
    body: JSON.stringify(body),
  };
  const r = await fetch(path, init);
  let data = null;
  try {
    data = await r.json();
  } catch {
    data = null;
  }
  return { status: r.status, ok: r.ok, data };
}

/// The error text of a failed answer.
const failure = (path, r) => (r.data && r.data.error) || `${path}: HTTP ${r.status}`;

/// POST that throws the server's error text.
async function post(path, body) {
  const r = await api(path, body);
  if (!r.ok) throw new Error(failure(path, r));
  return r.data;
}

// ---- status line -------------------------------------------------------------------------------

function setStatus(text, kind = 'info') {
  const s = $('status');
  s.textContent = text;
  s.className = kind;
  if (kind === 'error') state.error = text;
}

// ---- re-planning -------------------------------------------------------------------------------

// starting: a /api/start under way (it ends in a plan, so idle() waits for it too).
const planner = { inFlight: null, pending: null, starting: 0, waiters: [] };
const busy = () => !!(planner.inFlight || planner.pending || planner.starting);

/// Asks for a plan of the current state with a new revision; replaces any plan still pending.
function requestPlan() {
  planner.pending = {
    revision: ++state.sentRevision,
    planes: state.planes.map(P.clonePlane),
    first_plane: state.firstPlane,
    thickness_mm: state.options.thickness_mm,
    clearance_mm: state.options.clearance_mm,
    min_connection_mm: state.options.min_connection_mm,
  };
  pump();
}

function pump() {
  if (planner.inFlight || !planner.pending) {
    if (!busy()) for (const w of planner.waiters.splice(0)) w();
    refreshBusy();
    return;
  }
  const body = planner.pending;
  planner.pending = null;
  planner.inFlight = body;
  refreshBusy();
  api('/api/plan', body)
    .then((r) => onPlan(body, r), (e) => setStatus(`the editor's server cannot be reached (${e.message}): is crdbrd edit still running?`, 'error'))
    .finally(() => {
      planner.inFlight = null;
      pump();
    });
}

/// Resolves when no plan is in flight or pending (nor a start that will ask for one).
function idle() {
  if (!busy()) return Promise.resolve();
  return new Promise((resolve) => planner.waiters.push(resolve));
}

function onPlan(body, r) {
  const newest = body.revision === state.sentRevision;
  if (r.status === 409) {
    // Stale: a newer request replaced it. Ours always is when we sent a newer one; when not, the
    // newer one came from elsewhere (another tab on this editor).
    if (newest && !planner.pending) setStatus('this re-plan was replaced by a newer request (another editor tab?): edit again to re-plan', 'error');
    return;
  }
  if (!r.ok) {
    if (newest) setStatus(`re-plan ${body.revision} failed: ${failure('/api/plan', r)}` + (state.plan ? ` (showing revision ${state.shownRevision})` : ''), 'error');
    return;
  }
  const plan = r.data;
  if (!plan || plan.revision < state.shownRevision) return;
  const stepWasMax = !state.plan || Number($('step').value) >= Number($('step').max);
  state.plan = plan;
  state.planPlanes = body.planes;
  state.shownRevision = plan.revision;
  state.error = '';
  const maxStep = plan.pieces.reduce((m, p) => Math.max(m, p.step), 1);
  $('step').max = String(maxStep);
  if (stepWasMax || Number($('step').value) > maxStep) $('step').value = String(maxStep);
  stepText();
  state.explanation = null;
  if (view) view.setHighlight([]);
  if (view) {
    view.setPlan(plan);
    view.setStep(Number($('step').value));
  }
  refreshPanel();
  if (newest) {
    setStatus(`revision ${plan.revision}: ${plan.totals.pieces} pieces, re-planned in ${plan.seconds.toFixed(2)} s`);
    explainSelected();
  }
}

// ---- history -----------------------------------------------------------------------------------

const snapshot = () => ({ planes: state.planes.map(P.clonePlane), firstPlane: state.firstPlane, options: { ...state.options } });

function restore(s) {
  state.planes = s.planes.map(P.clonePlane);
  state.firstPlane = s.firstPlane;
  state.options = { ...s.options };
  if (state.selected >= state.planes.length) state.selected = -1;
}

/// Records the state before an edit (the redo list is dropped).
function remember() {
  state.undo.push(snapshot());
  if (state.undo.length > HISTORY_LIMIT) state.undo.shift();
  state.redo = [];
}

/// An edit: remember, change, show, re-plan.
function edit(change) {
  remember();
  change();
  changed();
}

function changed() {
  refreshPanel();
  refreshSelection();
  requestPlan();
}

function undo() {
  if (!state.undo.length) return;
  state.redo.push(snapshot());
  restore(state.undo.pop());
  changed();
}

function redo() {
  if (!state.redo.length) return;
  state.undo.push(snapshot());
  restore(state.redo.pop());
  changed();
}

// ---- editing -----------------------------------------------------------------------------------

function select(i) {
  state.selected = i >= 0 && i < state.planes.length ? i : -1;
  state.explanation = null;
  if (view) view.setHighlight([]);
  refreshSelection();
  refreshPanel();
  explainSelected();
}

function selectedPlane() {
  return state.selected >= 0 ? state.planes[state.selected] : null;
}

function setOffset(offset) {
  const p = selectedPlane();
  if (!p || !Number.isFinite(offset)) return;
  edit(() => (p.offset = offset));
}

function nudge(mm) {
  const p = selectedPlane();
  if (p) setOffset(Math.round((p.offset + mm) * 1000) / 1000);
}

function rotateSelected(which, sign) {
  const p = selectedPlane();
  const deg = Number($('angle').value);
  if (!p || !view || !view.centre || !Number.isFinite(deg)) return;
  edit(() => (state.planes[state.selected] = P.rotatePlane(p, which, sign * deg, view.centre.toArray())));
}

function deleteSelected() {
  if (state.selected < 0) return;
  const i = state.selected;
  edit(() => {
    const r = P.removePlane(state.planes, state.firstPlane, i);
    state.planes = r.planes;
    state.firstPlane = r.firstPlane;
    state.selected = -1;
  });
  select(-1);
}

function togglePin() {
  if (state.selected < 0) return;
  edit(() => (state.firstPlane = state.firstPlane === state.selected ? -1 : state.selected));
}

function setAddMode(on) {
  state.addMode = on;
  $('add').classList.toggle('active', on);
  if (view) {
    view.mode = on ? 'add' : 'select';
    view.canvas.style.cursor = on ? 'crosshair' : '';
    if (!on) view.setPreview(null);
  }
  if (on) setStatus('click on the mesh to place the new plane (Esc: cancel)');
}

/// The plane a click at `point` (face normal `normal`) makes in the chosen mode.
function planeAt(point, normal) {
  const mode = $('add-mode').value;
  const plane = mode === 'surface' ? P.planeThrough(normal, point) : P.axisPlane(mode, point);
  if (mode !== 'surface') plane.offset = Math.round(plane.offset * 10) / 10;
  return plane;
}

function addPlane(point, normal) {
  const plane = planeAt(point, normal);
  if (!plane.normal) return;
  setAddMode(false);
  edit(() => {
    state.planes.push(plane);
    state.selected = state.planes.length - 1;
  });
  select(state.planes.length - 1);
}

async function startFrom() {
  const from = $('start-from').value;
  const body = { from };
  if (from === 'grid' || from === 'quality') {
    const parts = $('start-n').value.split(/[x,\s]+/).filter((x) => x).map(Number);
    if (!parts.length || parts.some((n) => !Number.isInteger(n) || n < 0)) return setStatus('the count must be a whole number, or NXxNYxNZ for a grid', 'error');
    body.n = from === 'grid' && parts.length === 3 ? parts : parts[0];
  }
  planner.starting++;
  refreshBusy();
  try {
    setStatus(`sampling the planes (${from})…`, 'busy');
    const r = await post('/api/start', body);
    edit(() => {
      state.planes = r.planes.map(P.clonePlane);
      state.firstPlane = -1;
      state.selected = -1;
    });
    select(-1);
  } catch (e) {
    setStatus(`start: ${e.message}`, 'error');
  } finally {
    planner.starting--;
    pump();
  }
}

function setOption(key, input, min) {
  const v = Number(input.value);
  if (!Number.isFinite(v) || v < min || input.value.trim() === '') {
    input.value = String(state.options[key]);
    return setStatus(`${input.title || key}: needs a number of at least ${min}`, 'error');
  }
  if (v !== state.options[key]) edit(() => (state.options[key] = v));
}

// ---- why: /api/explain -------------------------------------------------------------------------

async function explainSelected() {
  const i = state.selected;
  const revision = state.shownRevision;
  if (i < 0 || !state.plan || revision !== state.sentRevision || i >= state.planPlanes.length) {
    refreshWhy();
    return;
  }
  try {
    const r = await post('/api/explain', { plane: i });
    if (state.selected !== i || state.shownRevision !== revision) return;
    state.explanation = r;
    if (view) view.setHighlight(r.pieces.flatMap((p) => p.blocked_by));
  } catch (e) {
    setStatus(`why: ${e.message}`, 'error');
  }
  refreshWhy();
}

// ---- save, layout, station ---------------------------------------------------------------------

async function save() {
  await idle();
  if (!state.plan || state.shownRevision !== state.sentRevision) throw new Error('the last re-plan failed: nothing to save');
  const r = await post('/api/save', {});
  state.saved = r;
  state.savedRevision = state.shownRevision;
  refreshOutput();
  setStatus(`saved ${r.design}`);
  return r;
}

async function saveButton() {
  try {
    await save();
  } catch (e) {
    setStatus(`save: ${e.message}`, 'error');
  }
}

async function layout() {
  try {
    if (state.savedRevision !== state.shownRevision || state.shownRevision !== state.sentRevision) await save();
    setStatus('laying out the saved design…', 'busy');
    state.layout = await post('/api/layout', { sheet: $('sheet').value.trim() });
    refreshOutput();
    setStatus(`laid out on ${state.layout.sheets} sheet(s)`);
  } catch (e) {
    setStatus(`layout: ${e.message}`, 'error');
  }
}

async function submit() {
  try {
    if (state.savedRevision !== state.shownRevision || state.shownRevision !== state.sentRevision) await save();
    state.submitted = await post('/api/submit', {});
    refreshOutput();
    setStatus('sent to the station');
  } catch (e) {
    setStatus(`send to station: ${e.message}`, 'error');
  }
}

// ---- the panel ---------------------------------------------------------------------------------

const fmt = (x, d = 0) => (Number.isFinite(x) ? x.toLocaleString('en-US', { maximumFractionDigits: d, minimumFractionDigits: d }) : '–');

/// The assembly slider's text: pieces up to step k shown, step k highlighted.
function stepText() {
  const k = Number($('step').value), n = Number($('step').max);
  $('step-text').textContent = k >= n ? `all ${n} steps` : `step ${k} of ${n}`;
}

function refreshBusy() {
  const planning = !!(planner.inFlight || planner.pending);
  document.body.classList.toggle('planning', busy());
  if (planning && !state.error) setStatus(`re-planning revision ${state.sentRevision}…`, 'busy');
}

function refreshPanel() {
  const plan = state.plan;
  const fresh = plan && state.shownRevision === state.sentRevision;
  $('totals').classList.toggle('stale', !fresh);
  if (plan) {
    const t = plan.totals;
    $('t-pieces').textContent = fmt(t.pieces);
    $('t-area').textContent = `${fmt(t.inserted_area_mm2)} mm²`;
    $('t-percent').textContent = `${fmt(t.percent, 1)} % of ${fmt(t.candidate_area_mm2)} mm²`;
    $('t-time').textContent = `${fmt(plan.seconds, 2)} s`;
    $('t-reused').textContent = `${plan.reused_steps} of ${plan.total_steps}`;
    $('t-revision').textContent = String(state.shownRevision);
  }
  // The plane list: the current planes; their numbers from the shown plan when it is theirs.
  const body = $('plane-rows');
  body.replaceChildren();
  state.planes.forEach((p, i) => {
    const tr = document.createElement('tr');
    const st = fresh && plan.planes[i] ? plan.planes[i] : null;
    tr.dataset.index = String(i);
    tr.classList.toggle('selected', i === state.selected);
    tr.classList.toggle('twin', !!st && st.twin_of >= 0);
    const marks = [];
    if (i === state.firstPlane) marks.push('<span class="badge first" title="pinned as the first piece">1st</span>');
    if (st && st.twin_of >= 0) marks.push(`<span class="badge twin" title="the same plane as #${st.twin_of + 1}: dropped">twin of #${st.twin_of + 1}</span>`);
    tr.innerHTML = `<td>${i + 1}</td><td>${P.normalText(p.normal)} <span class="muted">d=</span>${fmt(p.offset, 1)} ${marks.join(' ')}</td>` +
      `<td class="num">${st ? st.pieces : '…'}</td>` +
      `<td class="num">${st ? `${fmt(st.kept_area_mm2)} / ${fmt(st.candidate_area_mm2)}` : '…'}</td>`;
    tr.addEventListener('click', () => select(i === state.selected ? -1 : i));
    body.appendChild(tr);
  });
  $('plane-count').textContent = String(state.planes.length);
  // The selected plane's controls.
  const p = selectedPlane();
  $('selected').classList.toggle('none', !p);
  $('sel-title').textContent = p ? `Plane #${state.selected + 1}` : 'No plane selected';
  for (const el of $('selected').querySelectorAll('input, button')) el.disabled = !p;
  if (p) {
    const active = document.activeElement;
    ['nx', 'ny', 'nz'].forEach((id, k) => active !== $(id) && ($(id).value = String(Math.round(p.normal[k] * 1e4) / 1e4)));
    if (active !== $('offset')) $('offset').value = String(Math.round(p.offset * 1000) / 1000);
    $('pin').textContent = state.firstPlane === state.selected ? 'Unpin first piece' : 'Pin as first piece';
  } else {
    for (const id of ['nx', 'ny', 'nz', 'offset']) $(id).value = '';
  }
  for (const [k, id] of [['thickness_mm', 'thickness'], ['clearance_mm', 'clearance'], ['min_connection_mm', 'min-connection']])
    if (document.activeElement !== $(id)) $(id).value = String(state.options[k]);
  $('undo').disabled = !state.undo.length;
  $('redo').disabled = !state.redo.length;
  refreshWhy();
}

function refreshWhy() {
  const box = $('why-list');
  box.replaceChildren();
  const e = state.explanation;
  if (state.selected < 0) return ($('why-note').textContent = 'Select a plane to see why it lost area.');
  if (!e) return ($('why-note').textContent = state.shownRevision === state.sentRevision ? '…' : 'waiting for the re-plan…');
  $('why-note').textContent = e.pieces.length || e.refused.length ? '' : 'Nothing lost: every candidate of this plane is in the design, whole.';
  for (const c of e.pieces) {
    const li = document.createElement('li');
    const by = c.blocked_by.length ? `blocked by piece ${c.blocked_by.join(', ')}` : 'clipped';
    li.innerHTML = `<b>piece ${c.id}</b> lost ${fmt(c.clipped_mm2)} mm²: <span class="blocker">${by}</span>`;
    box.appendChild(li);
  }
  for (const r of e.refused) {
    const li = document.createElement('li');
    li.className = 'refused';
    li.innerHTML = `<b>${fmt(r.area_mm2)} mm²</b> not placed (${r.reason}): `;
    li.appendChild(document.createTextNode(r.why));
    box.appendChild(li);
  }
}

function refreshOutput() {
  const s = state.saved;
  $('saved').hidden = !s;
  if (s) {
    $('saved-design').textContent = s.design;
    $('saved-planes').textContent = s.planes_file;
    $('saved-command').textContent = s.command;
  }
  const l = state.layout;
  $('layout-result').hidden = !l;
  if (l) {
    $('preview').href = l.preview;
    $('preview').textContent = `preview.pdf (${l.sheets} sheet${l.sheets === 1 ? '' : 's'})`;
  }
  $('submitted').hidden = !state.submitted;
  if (state.submitted) $('submitted').textContent = `station: ${JSON.stringify(state.submitted)}`;
}

function refreshSelection() {
  if (view) view.setSelection(state.selected, selectedPlane());
}

// ---- input wiring ------------------------------------------------------------------------------

function wire() {
  $('add').addEventListener('click', () => setAddMode(!state.addMode));
  $('fit').addEventListener('click', () => view && view.fit());
  $('undo').addEventListener('click', undo);
  $('redo').addEventListener('click', redo);
  $('start').addEventListener('click', startFrom);
  $('start-from').addEventListener('change', () => ($('start-n').disabled = !['grid', 'quality'].includes($('start-from').value)));
  $('thickness').addEventListener('change', (e) => setOption('thickness_mm', e.target, 0.1));
  $('clearance').addEventListener('change', (e) => setOption('clearance_mm', e.target, -Infinity));
  $('min-connection').addEventListener('change', (e) => setOption('min_connection_mm', e.target, 0));
  $('offset').addEventListener('change', (e) => setOffset(Number(e.target.value)));
  for (const id of ['nx', 'ny', 'nz'])
    $(id).addEventListener('change', () => {
      const n = P.parseNormal(['nx', 'ny', 'nz'].map((k) => Number($(k).value)));
      if (!n) return setStatus('the normal needs three numbers, not all zero', 'error');
      const p = selectedPlane();
      const c = view && view.centre ? P.project(p, view.centre.toArray()) : P.scale(p.normal, p.offset);
      edit(() => (state.planes[state.selected] = P.planeThrough(n, c)));
    });
  $('minus').addEventListener('click', () => nudge(-1));
  $('plus').addEventListener('click', () => nudge(1));
  $('tilt-minus').addEventListener('click', () => rotateSelected('a', -1));
  $('tilt-plus').addEventListener('click', () => rotateSelected('a', 1));
  $('turn-minus').addEventListener('click', () => rotateSelected('b', -1));
  $('turn-plus').addEventListener('click', () => rotateSelected('b', 1));
  $('pin').addEventListener('click', togglePin);
  $('delete').addEventListener('click', deleteSelected);
  $('step').addEventListener('input', () => {
    stepText();
    if (view) view.setStep(Number($('step').value));
  });
  for (const k of ['mesh', 'ghosts', 'labels', 'arrows'])
    $(`show-${k}`).addEventListener('change', (e) => view && view.setVisibility({ [k]: e.target.checked }));
  $('save').addEventListener('click', saveButton);
  $('layout').addEventListener('click', layout);
  $('submit').addEventListener('click', submit);
  window.addEventListener('keydown', onKey);
}

function onKey(e) {
  const t = e.target;
  // In a text field the browser's own undo; in a number field ours (its typing is not yet an edit).
  const inText = t && (t.tagName === 'TEXTAREA' || (t.tagName === 'INPUT' && t.type === 'text'));
  const inField = t && (t.tagName === 'INPUT' || t.tagName === 'SELECT' || t.tagName === 'TEXTAREA');
  const mod = e.ctrlKey || e.metaKey;
  const key = e.key.toLowerCase();
  if (mod && !inText && (key === 'z' || key === 'y')) {
    e.preventDefault();
    if (inField) t.blur();
    return key === 'y' || e.shiftKey ? redo() : undo();
  }
  if (inField || mod || e.altKey) return;
  if (e.key === 'Escape') return state.addMode ? setAddMode(false) : select(-1);
  if (key === 'a') return setAddMode(!state.addMode);
  if (key === 'f') return view && view.fit();
  if (state.selected < 0) return;
  const step = e.shiftKey ? 10 : 1;
  if (e.key === 'ArrowUp' || e.key === 'ArrowRight') return e.preventDefault(), nudge(step);
  if (e.key === 'ArrowDown' || e.key === 'ArrowLeft') return e.preventDefault(), nudge(-step);
  if (e.key === 'Delete' || e.key === 'Backspace') return e.preventDefault(), deleteSelected();
}

/// The view's callbacks.
const viewEvents = {
  addPoint: (point, normal) => addPlane(point, normal),
  hover: (point, normal) => view.setPreview(point ? planeAt(point, normal) : null),
  selectPlane: (i) => select(i),
  drag(phase, offset) {
    const p = selectedPlane();
    if (!p) return;
    if (phase === 'start') return remember();
    p.offset = offset;
    if (document.activeElement !== $('offset')) $('offset').value = String(offset);
    requestPlan();
    if (phase === 'end') refreshPanel();
  },
};

// ---- start -------------------------------------------------------------------------------------

/// The mesh of GET /api/mesh: uint32 V, uint32 T, V*3 float32, T*3 uint32 (little endian).
function parseMesh(buf) {
  const d = new DataView(buf);
  if (buf.byteLength < 8) throw new Error('the mesh answer is too short');
  const V = d.getUint32(0, true), T = d.getUint32(4, true);
  if (buf.byteLength !== 8 + V * 12 + T * 12) throw new Error(`the mesh answer has ${buf.byteLength} bytes, not ${8 + V * 12 + T * 12} for ${V} vertices and ${T} triangles`);
  const pos = new Float32Array(V * 3), idx = new Uint32Array(T * 3);
  for (let i = 0; i < V * 3; i++) pos[i] = d.getFloat32(8 + 4 * i, true);
  for (let i = 0, o = 8 + V * 12; i < T * 3; i++) idx[i] = d.getUint32(o + 4 * i, true);
  return { pos, idx };
}

async function main() {
  wire();
  try {
    view = new View($('view'), viewEvents);
  } catch (e) {
    setStatus(`no 3D view: WebGL is not available in this browser (${e.message}); the plane list still works`, 'error');
  }
  try {
    const s = await api('/api/session');
    if (!s.ok) throw new Error(failure('/api/session', s));
    state.session = s.data;
    state.planes = s.data.planes.map(P.clonePlane);
    state.firstPlane = s.data.first_plane;
    state.options = { ...state.options, ...s.data.options };
    $('mesh-name').textContent = s.data.mesh.name;
    $('mesh-info').textContent = `${fmt(s.data.mesh.triangles)} triangles`;
    $('output-dir').textContent = s.data.output;
    $('submit').hidden = !s.data.station;
    refreshPanel();
    requestPlan();
    const m = await fetch('/api/mesh');
    if (!m.ok) throw new Error(`/api/mesh: HTTP ${m.status}`);
    const mesh = parseMesh(await m.arrayBuffer());
    if (view) {
      view.setMesh(mesh.pos, mesh.idx);
      if (state.plan) view.setPlan(state.plan), view.setStep(Number($('step').value));
      refreshSelection();
    }
    state.ready = true;
  } catch (e) {
    setStatus(`cannot load the session: ${e.message}`, 'error');
  }
}

// ---- test hook (read-only) ---------------------------------------------------------------------

const copy = (x) => (x === null || x === undefined ? x : structuredClone(x));
window.crdbrdEditor = Object.freeze({
  get ready() { return state.ready; },
  get revision() { return state.shownRevision; },
  get sentRevision() { return state.sentRevision; },
  get totals() { return state.plan ? copy(state.plan.totals) : null; },
  get planes() {
    const fresh = state.plan && state.shownRevision === state.sentRevision;
    return state.planes.map((p, i) => ({ ...P.clonePlane(p), stats: fresh && state.plan.planes[i] ? copy(state.plan.planes[i]) : null }));
  },
  get selected() { return state.selected; },
  get firstPlane() { return state.firstPlane; },
  get options() { return { ...state.options }; },
  get explanation() { return copy(state.explanation); },
  get error() { return state.error; },
  get saved() { return copy(state.saved); },
  get layout() { return copy(state.layout); },
  get canUndo() { return state.undo.length > 0; },
  get canRedo() { return state.redo.length > 0; },
  get addMode() { return state.addMode; },
  handleScreenPosition: () => (view ? view.handleScreenPosition() : null),
  meshScreenPoint: () => (view ? view.meshScreenPoint() : null),
  idle,
});

main();
