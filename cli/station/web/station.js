// The operator's page (index.html): machines, the queue, each job's previews, start/pause/resume/
// abort, the design editor of a planned job, live progress and the head's path from /api/events. Plain JavaScript, no external
// resources. Every request carries X-Crdbrd-Client: the station refuses a request that changes
// something without it (a page of another site cannot send it), and the token when there is one.
"use strict";
const jobs = new Map(), machines = new Map(), paths = new Map();
// A station that requires its token is opened as /?token=TOKEN: the page keeps it for this tab,
// takes it out of the address bar, sends it as a header and adds it to the links it shows.
const params = new URLSearchParams(location.search);
if (params.has("token")) { sessionStorage.setItem("crdbrd-token", params.get("token")); history.replaceState(null, "", location.pathname); }
const token = sessionStorage.getItem("crdbrd-token") || "";
// X-Crdbrd-Client on every request (the station requires it on each one that changes something).
const headers = token ? {"X-Crdbrd-Client": "page", Authorization: "Bearer " + token} : {"X-Crdbrd-Client": "page"};
const withToken = url => token ? url + (url.includes("?") ? "&" : "?") + "token=" + encodeURIComponent(token) : url;
const esc = s => String(s).replace(/[&<>"']/g, c => ({"&":"&amp;","<":"&lt;",">":"&gt;",'"':"&quot;","'":"&#39;"}[c]));
async function api(method, url, body) {
  const r = await fetch(url, {method, headers, body});
  const j = await r.json().catch(() => ({error: r.statusText}));
  if (!r.ok) throw new Error(j.error || r.statusText);
  return j;
}
function actions(j) {
  const b = (a, label, cls) => `<button class="${cls||""}" data-job="${j.id}" data-action="${a}">${label}</button>`;
  switch (j.state) {
    case "ready": return b("start", "start sheet " + j.sheet, "start") + b("abort", "withdraw");
    case "interrupted": return b("start", "resume", "start") + b("abort", "withdraw");
    case "cutting": return b("pause", "pause") + b("abort", "abort", "abort");
    case "paused": return b("resume", "resume") + b("abort", "abort", "abort");
    case "queued": return b("abort", "withdraw");
    default: return "";
  }
}
// A planned job's design editor (a process of the station's, docs/station.md): "edit" opens it in
// a new tab; while it is open, a link to it and "close editor".
function editing(j) {
  if (j.editor && /^http:\/\//.test(j.editor.url))
    return `<a class="editor" href="${esc(j.editor.url)}" target="_blank" rel="noopener">editor</a> ` +
           `<button data-job="${j.id}" data-action="edit/close">close editor</button>`;
  return j.editable ? `<button class="edit" data-job="${j.id}" data-action="edit">edit</button>` : "";
}
async function openEditor(id) {
  // The tab is opened now, in the click (one opened when the answer comes would be a blocked
  // pop-up), and sent to the editor then; it gets no handle on this page.
  const tab = window.open("", "_blank");
  try {
    const e = await api("POST", `/api/jobs/${id}/edit`);
    if (!/^http:\/\//.test(e.url || "")) throw new Error("the station answered no editor address");
    if (tab) { tab.opener = null; tab.location.href = e.url; } else window.open(e.url, "_blank", "noopener");
    if (e.note) alert(e.note);
    const j = jobs.get(Number(id));
    if (j) { j.editor = {url: e.url, pid: e.pid}; renderJobs(); }
  } catch (err) { if (tab) tab.close(); alert(err.message); }
}
function files(j) {
  if (!["ready","cutting","paused","done","interrupted","aborted"].includes(j.state)) return "";
  const f = `/api/jobs/${j.id}/files/`;
  const paper = {a4: "A4", letter: "Letter", a3: "A3"}[String((j.options || {}).print || "").toLowerCase()];
  const print = paper ? ` <a href="${withToken(f + "print-" + paper + ".pdf")}" target="_blank">print-${paper}.pdf</a>` : "";
  return `<a href="${withToken(f + "preview.pdf")}" target="_blank">preview.pdf</a>${print}<br>` +
         `<a href="${withToken(f + "sheet-" + j.sheet + ".svg")}" target="_blank"><img class="thumb" src="${withToken(f + "sheet-" + j.sheet + ".png")}" alt="sheet ${j.sheet}"></a>`;
}
function renderJobs() {
  const rows = [...jobs.values()].sort((a, b) => b.id - a.id).map(j =>
    `<tr><td>${j.id}</td><td>${esc(j.name)}<div class="msg">${esc(j.message)}</div></td><td class="state">${esc(j.state)}</td>` +
    `<td><progress max="1" value="${j.progress}"></progress> ${(100*j.progress).toFixed(1)} %</td>` +
    `<td>${esc(j.machine)}<br>sheet ${j.sheet} of ${j.sheets || "?"}</td><td>${files(j)}</td><td>${actions(j)}${editing(j)}</td></tr>`);
  document.querySelector("#jobs tbody").innerHTML = rows.join("");
}
function renderMachines() {
  const tb = document.querySelector("#machines tbody");
  for (const m of machines.values()) {
    let tr = document.getElementById("m-" + m.name);
    if (!tr) {
      tr = document.createElement("tr"); tr.id = "m-" + m.name;
      tr.innerHTML = "<td></td><td class=state></td><td></td><td></td><td></td><td><canvas width=240 height=160></canvas></td>";
      tb.appendChild(tr);
      const o = document.createElement("option"); o.textContent = m.name; document.getElementById("machine").appendChild(o);
    }
    const c = tr.children;
    c[0].textContent = m.name; c[1].textContent = m.state; c[2].textContent = m.job ? "#" + m.job : "";
    c[3].innerHTML = m.job ? `<progress max="1" value="${m.progress}"></progress>` : esc(m.message || "");
    c[4].textContent = m.device + " / " + m.profile;
  }
}
// The sheet's program, parsed into segments [line, x0, y0, x1, y1, cutting]: drawn grey, and red
// up to the line the machine is executing, so the cut path shows as it goes.
const programs = new Map();  // machine name -> {job, segs, upto}
function parseGcode(text) {
  const segs = []; let x = 0, y = 0, mode = 0, s = 0;
  text.split("\n").forEach((raw, i) => {
    const l = raw.replace(/;.*$/, "").replace(/\(.*?\)/g, "").toUpperCase();
    let nx = x, ny = y, moved = false;
    for (const m of l.matchAll(/([GXYS])\s*(-?[0-9.]+)/g)) {
      const v = Number(m[2]);
      if (m[1] === "G" && (v === 0 || v === 1)) mode = v;
      else if (m[1] === "X") { nx = v; moved = true; }
      else if (m[1] === "Y") { ny = v; moved = true; }
      else if (m[1] === "S") s = v;
    }
    if (moved) { segs.push([i, x, y, nx, ny, mode === 1 && s > 0]); x = nx; y = ny; }
  });
  return segs;
}
function parseHpgl(text) {
  const segs = []; let x = 0, y = 0;
  text.split("\n").forEach((raw, i) => {
    for (const cmd of raw.toUpperCase().split(";")) {
      const op = cmd.trim().slice(0, 2), nums = cmd.trim().slice(2).split(",").filter(v => v !== "").map(Number);
      if (op !== "PU" && op !== "PD") continue;
      for (let k = 0; k + 1 < nums.length; k += 2) { segs.push([i, x, y, nums[k], nums[k + 1], op === "PD"]); x = nums[k]; y = nums[k + 1]; }
    }
  });
  return segs;
}
async function loadProgram(name, jobId) {
  const j = jobs.get(jobId); if (!j) return;
  for (const ext of ["gcode", "hpgl"]) {
    const r = await fetch(withToken(`/api/jobs/${jobId}/files/sheet-${j.sheet}.${ext}`), {headers});
    if (!r.ok) continue;
    const text = await r.text();
    programs.set(name, {job: jobId, segs: ext === "gcode" ? parseGcode(text) : parseHpgl(text), upto: -1});
    drawPath(name);
    return;
  }
}
function drawPath(name) {
  const tr = document.getElementById("m-" + name); if (!tr) return;
  const cv = tr.querySelector("canvas"), g = cv.getContext("2d"), pts = paths.get(name) || [];
  const prog = programs.get(name), m = machines.get(name);
  g.clearRect(0, 0, cv.width, cv.height);
  const segs = prog && m && m.job === prog.job ? prog.segs.filter(q => q[5]) : [];
  const all = segs.length ? segs.flatMap(q => [[q[1], q[2]], [q[3], q[4]]]) : pts;
  if (all.length < 2) return;
  let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
  for (const [x, y] of all) { x0 = Math.min(x0, x); y0 = Math.min(y0, y); x1 = Math.max(x1, x); y1 = Math.max(y1, y); }
  const s = Math.min((cv.width - 8) / Math.max(1, x1 - x0), (cv.height - 8) / Math.max(1, y1 - y0));
  const X = x => 4 + (x - x0) * s, Y = y => cv.height - 4 - (y - y0) * s;
  if (segs.length) {
    for (const done of [false, true]) {
      g.strokeStyle = done ? "#c33" : "#bbb"; g.lineWidth = done ? 1.5 : 1; g.beginPath();
      for (const q of segs) if ((q[0] <= prog.upto) === done) { g.moveTo(X(q[1]), Y(q[2])); g.lineTo(X(q[3]), Y(q[4])); }
      g.stroke();
    }
    return;
  }
  // No program to draw (a resumed cut): the head's reported positions.
  g.strokeStyle = "#c33"; g.beginPath();
  pts.forEach(([x, y], i) => { i ? g.lineTo(X(x), Y(y)) : g.moveTo(X(x), Y(y)); });
  g.stroke();
}
function onEvent(kind, d) {
  if (kind === "job") { jobs.set(d.id, d); renderJobs(); }
  else if (kind === "machine") {
    const was = machines.get(d.name);
    if (d.job && (!was || was.job !== d.job)) { paths.set(d.name, []); programs.delete(d.name); loadProgram(d.name, d.job); }
    machines.set(d.name, d); renderMachines();
  } else if (kind === "progress" && d.machine) {
    const m = machines.get(d.machine); if (m) { m.progress = d.fraction; renderMachines(); }
    const j = jobs.get(d.job); if (j) { j.progress = d.fraction; renderJobs(); }
    const p = paths.get(d.machine) || []; p.push([d.x, d.y]); paths.set(d.machine, p);
    const prog = programs.get(d.machine);
    if (prog && d.resumed) programs.delete(d.machine);  // a resume: its lines are not the file's
    else if (prog && d.line >= 0) prog.upto = Math.max(prog.upto, d.line);
    drawPath(d.machine);
  }
}
async function events() {
  // fetch rather than EventSource, so the token can go in a header.
  for (;;) {
    try {
      const r = await fetch("/api/events", {headers});
      if (!r.ok) throw new Error("events: " + r.status);
      document.getElementById("status").textContent = "live";
      const reader = r.body.getReader(), dec = new TextDecoder();
      let buf = "";
      for (;;) {
        const {value, done} = await reader.read(); if (done) break;
        buf += dec.decode(value, {stream: true});
        let at;
        while ((at = buf.indexOf("\n\n")) >= 0) {
          const block = buf.slice(0, at); buf = buf.slice(at + 2);
          let kind = "message", data = "";
          for (const line of block.split("\n")) {
            if (line.startsWith("event: ")) kind = line.slice(7);
            else if (line.startsWith("data: ")) data += line.slice(6);
          }
          if (data) onEvent(kind, JSON.parse(data));
        }
      }
    } catch (e) { document.getElementById("status").textContent = "offline (" + e.message + "), retrying"; }
    await new Promise(r => setTimeout(r, 2000));
    load();
  }
}
async function load() {
  try {
    for (const m of (await api("GET", "/api/machines")).machines) machines.set(m.name, m);
    for (const j of (await api("GET", "/api/jobs")).jobs) jobs.set(j.id, j);
    renderMachines(); renderJobs();
    for (const m of machines.values()) if (m.job && !programs.has(m.name)) loadProgram(m.name, m.job);
  } catch (e) { document.getElementById("status").textContent = e.message; }
}
document.getElementById("jobs").addEventListener("click", async ev => {
  const b = ev.target.closest("button"); if (!b) return;
  if (b.dataset.action === "edit") return openEditor(b.dataset.job);
  if (b.dataset.action === "start" && !confirm("Start the machine for job #" + b.dataset.job + "? The sheet must be in place.")) return;
  try { onEvent("job", await api("POST", `/api/jobs/${b.dataset.job}/${b.dataset.action}`)); }
  catch (e) { alert(e.message); }
});
document.getElementById("submit").addEventListener("submit", async ev => {
  ev.preventDefault();
  const f = document.getElementById("mesh").files[0]; if (!f) return;
  const q = new URLSearchParams({name: f.name, grid: document.getElementById("grid").value,
                                 sheet: document.getElementById("sheet").value, machine: document.getElementById("machine").value});
  const print = document.getElementById("print").value; if (print) q.set("print", print);
  const msg = document.getElementById("submitmsg");
  try { const j = await api("POST", "/api/jobs?" + q, f); onEvent("job", j); msg.textContent = "job #" + j.id + " queued"; }
  catch (e) { msg.textContent = e.message; }
});
load().then(events);
