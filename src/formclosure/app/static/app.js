// formclosure serve: the page. It uses only the HTTP API (POST /api/part, POST /api/solve,
// GET /api/progress, GET /api/results/{id}/views and /report); nothing is fetched from
// elsewhere.
"use strict";

const W = 800, H = 560, PAD = 34;  // the drawing's view box, in pixels
const SVGNS = "http://www.w3.org/2000/svg";
const $ = (id) => document.getElementById(id);

const state = {
  tab: (crypto.randomUUID ? crypto.randomUUID() : String(Math.random()).slice(2)),
  file: null,      // the part file (a File)
  part: null,      // POST /api/part's answer
  result: null,    // POST /api/solve's answer (formclosure solve --json)
  resultId: null,  // its id for the views and the report
  notes: [],
  fixed: [],       // [x, y] locators placed by dragging
  zones: [],       // [x0, y0, x1, y1] keep-out boxes drawn
  solving: false,
  controller: null,
  sequence: 0,     // the latest request's number
  shown: 0,        // the number of the request whose answer (or error) is on screen
  view: null,      // the part-to-pixel map
};
window.formclosure = state;  // (the browser tests read it)

// --- the options ---------------------------------------------------------------------------

function options() {
  const o = {};
  for (const id of ["margin", "torque_scale", "contacts", "friction", "time_limit"]) {
    const v = $(id).value.trim();
    if (v !== "") o[id] = v;
  }
  return o;
}

function form(withOptions) {
  const f = new FormData();
  f.append("part", state.file, state.file.name);
  const o = options();
  if (!withOptions) {  // reading the part: only the margin matters (its usable edges)
    if (o.margin !== undefined) f.append("margin", o.margin);
    return f;
  }
  for (const [k, v] of Object.entries(o)) f.append(k, v);
  for (const z of state.zones) f.append("keep_out", z.map(String).join(","));
  for (const p of state.fixed) f.append("fixed", p.map(String).join(","));
  f.append("tab", state.tab);
  return f;
}

// --- talking to the server -----------------------------------------------------------------

async function errorOf(response) {
  try {
    const body = await response.json();
    if (body && body.error) return body.error;
  } catch (e) { /* not JSON */ }
  return `the server answered ${response.status} ${response.statusText}`;
}

async function loadPart() {
  showError("");
  state.part = null;
  state.result = null;
  state.resultId = null;
  render();
  setStatus("reading the part", "running");
  const sequence = ++state.sequence;
  let response;
  try {
    response = await fetch("/api/part", { method: "POST", body: form(false) });
  } catch (e) {
    return fail(`the server cannot be reached (${e.message})`);
  }
  if (sequence !== state.sequence) return false;
  if (!response.ok) {
    const message = await errorOf(response);
    state.shown = sequence;
    return fail(message);
  }
  state.part = await response.json();
  state.notes = state.part.notes || [];
  state.view = null;
  render();
  return true;
}

function fail(message) {
  showError(message);
  setStatus("error", "");
  stopProgress();
  return false;
}

async function solve() {
  if (!state.file || !state.part) return;
  if (state.controller) state.controller.abort();  // every change cancels the solve in flight
  const controller = new AbortController();
  state.controller = controller;
  const sequence = ++state.sequence;
  state.solving = true;
  showError("");
  setStatus("searching", "running");
  startProgress();
  render();
  let response;
  try {
    response = await fetch("/api/solve", { method: "POST", body: form(true), signal: controller.signal });
  } catch (e) {
    if (e.name === "AbortError") return;
    state.solving = false;
    return fail(`the server cannot be reached (${e.message})`);
  }
  if (sequence !== state.sequence) return;
  state.solving = false;
  state.controller = null;
  stopProgress();
  if (!response.ok) {
    const message = await errorOf(response);
    if (response.status === 409) return;  // replaced by a newer solve
    state.result = null;
    state.shown = sequence;
    render();
    return fail(message);
  }
  const doc = await response.json();
  if (sequence !== state.sequence) return;
  state.result = doc;
  state.resultId = response.headers.get("X-Formclosure-Result");
  try {
    const extra = JSON.parse(response.headers.get("X-Formclosure-Notes") || "[]");
    state.notes = [...new Set([...(state.part.notes || []), ...extra])];
  } catch (e) { /* no notes */ }
  showResult();
  render();
  state.shown = sequence;
  loadViews(sequence);
}

async function loadViews(sequence) {
  const box = state.part && state.part.kind === "solid" ? $("solid-views") : $("views");
  $("views").innerHTML = "";
  $("solid-views").innerHTML = "";
  if (!state.resultId) return;
  const response = await fetch(`/api/results/${state.resultId}/views`);
  if (!response.ok || sequence !== state.sequence) return;
  const body = await response.json();
  box.innerHTML = body.views.join("");
}

let progressTimer = null;
function startProgress() {
  stopProgress();
  const started = performance.now();
  progressTimer = setInterval(async () => {
    let info;
    try {
      info = await (await fetch(`/api/progress?tab=${encodeURIComponent(state.tab)}`)).json();
    } catch (e) { return; }
    if (!state.solving) return;
    const seconds = ((performance.now() - started) / 1000).toFixed(1);
    if (info.state !== "running" || info.quality === undefined) {
      $("progress").textContent = `${seconds} s`;
      return;
    }
    const gap = info.upper_bound - info.quality;
    $("progress").textContent =
      `${seconds} s: best Q ${info.quality.toFixed(6)}, no grasp above ${info.upper_bound.toFixed(6)} ` +
      `(gap ${gap.toExponential(1)}), ${info.solved} sets solved`;
  }, 250);
}
function stopProgress() {
  if (progressTimer) clearInterval(progressTimer);
  progressTimer = null;
  $("progress").textContent = "";
}

// --- what is shown beside the drawing -------------------------------------------------------

function setStatus(text, kind) {
  const s = $("status");
  s.textContent = text;
  s.className = `status ${kind || ""}`;
}

function showError(message) {
  $("error").textContent = message;
}

function fmt(x, digits = 6) {
  if (Math.abs(x) < 1e-12) return "0";  // (cos 90 degrees and the like)
  return Number(x).toPrecision(digits).replace(/\.?0+(e|$)/, "$1");
}

function showResult() {
  const doc = state.result;
  const summary = $("summary");
  summary.dataset.quality = String(doc.quality);
  summary.dataset.status = doc.status;
  const proven = doc.status === "optimal";
  if (!doc.form_closure) {
    setStatus(doc.status.startsWith("no form") ? doc.status : `no grasp found: ${doc.status}`, "stopped");
    summary.innerHTML = "";
  } else {
    setStatus(proven ? "optimal" : `stopped: ${doc.status}`, proven ? "optimal" : "stopped");
    const bound = doc.upper_bound_global;
    summary.innerHTML =
      `<b>Q = ${fmt(doc.quality, 7)}</b>, ${escapeHtml(doc.status)}; no grasp on the part has Q above ` +
      `${fmt(bound, 7)} (certified gap ${Number(doc.gap).toExponential(1)}). ` +
      `${doc.contact_count} contacts, torque scale ${fmt(doc.torque_scale)}` +
      (doc.friction ? `, friction ${doc.friction}` : "") + ".";
  }
  $("download-json").disabled = false;
  $("download-report").disabled = !state.resultId;
}

function escapeHtml(text) {
  return String(text).replace(/[&<>"']/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" }[c]));
}

function renderTable() {
  const body = $("contacts-table").querySelector("tbody");
  body.innerHTML = "";
  const contacts = (state.result && state.result.contacts) || [];
  contacts.forEach((c, i) => {
    const where = c.point ? c.point.map((x) => fmt(x)).join(", ") : "-";
    const edge = c.edge !== undefined ? c.edge : c.label;
    const cells = [i + 1, edge, where, c.normal.map((x) => fmt(x, 4)).join(", "),
      c.source || "-", c.outline_position === null || c.outline_position === undefined ? "-" : fmt(c.outline_position),
      c.fixed ? "yes" : ""];
    const row = document.createElement("tr");
    row.innerHTML = cells.map((x) => `<td>${escapeHtml(x)}</td>`).join("");
    body.appendChild(row);
  });
}

function renderLists() {
  const list = (id, items, text, remove) => {
    const ul = $(id);
    ul.innerHTML = items.length ? "" : "<li class='muted'>none</li>";
    items.forEach((item, i) => {
      const li = document.createElement("li");
      li.textContent = text(item);
      const b = document.createElement("button");
      b.textContent = "remove";
      b.title = "remove and solve again";
      b.onclick = () => { remove(i); solve(); };
      li.appendChild(b);
      ul.appendChild(li);
    });
  };
  list("fixed-list", state.fixed, (p) => `(${fmt(p[0])}, ${fmt(p[1])})`, (i) => state.fixed.splice(i, 1));
  list("zone-list", state.zones, (z) => `(${fmt(z[0])}, ${fmt(z[1])}) to (${fmt(z[2])}, ${fmt(z[3])})`,
    (i) => state.zones.splice(i, 1));
  $("clear").disabled = !(state.fixed.length || state.zones.length);
  const notes = $("notes");
  notes.innerHTML = "";
  for (const n of state.notes) {
    const li = document.createElement("li");
    li.textContent = n;
    notes.appendChild(li);
  }
}

// --- the drawing ---------------------------------------------------------------------------

function el(name, attrs, parent) {
  const e = document.createElementNS(SVGNS, name);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}

function makeView(part) {
  const [x0, y0, x1, y1] = part.bounds;
  const size = Math.max(x1 - x0, y1 - y0) || 1;
  const arrow = 0.14 * size;
  const lo = [x0 - arrow, y0 - arrow], hi = [x1 + arrow, y1 + arrow];
  const s = Math.min((W - 2 * PAD) / (hi[0] - lo[0]), (H - 2 * PAD) / (hi[1] - lo[1]));
  const ox = (W - s * (hi[0] - lo[0])) / 2, oy = (H - s * (hi[1] - lo[1])) / 2;
  return {
    size, arrow, s,
    px: (p) => [ox + (p[0] - lo[0]) * s, H - oy - (p[1] - lo[1]) * s],
    part: (q) => [lo[0] + (q[0] - ox) / s, lo[1] + (H - oy - q[1]) / s],
  };
}

function pointer(event) {
  const svg = $("drawing");
  const pt = svg.createSVGPoint();
  pt.x = event.clientX;
  pt.y = event.clientY;
  const q = pt.matrixTransform(svg.getScreenCTM().inverse());
  return [q.x, q.y];
}

function nearestOnOutline(p) {
  // the nearest point of the usable part of an edge (where a locator may stand)
  let best = null;
  for (const e of state.part.edges) {
    if (!e.usable) continue;
    const [a, b] = e.usable;
    const dx = b[0] - a[0], dy = b[1] - a[1];
    const len2 = dx * dx + dy * dy;
    let t = len2 > 0 ? ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2 : 0;
    t = Math.min(1, Math.max(0, t));
    const q = [a[0] + t * dx, a[1] + t * dy];
    const d = Math.hypot(q[0] - p[0], q[1] - p[1]);
    if (!best || d < best.d) best = { d, q, edge: e.label };
  }
  return best;
}

function render() {
  renderTable();
  renderLists();
  const svg = $("drawing");
  svg.innerHTML = "";
  svg.setAttribute("viewBox", `0 0 ${W} ${H}`);
  const part = state.part;
  $("hint").style.display = part && part.kind === "outline" ? "none" : "flex";
  $("drawing-box").style.display = part && part.kind === "solid" ? "none" : "block";
  $("howto").style.display = part && part.kind === "outline" ? "block" : "none";
  if (part && part.kind === "edge table") $("hint").textContent = "an edge table has no drawing; its grasp is in the table";
  if (!part || part.kind !== "outline") return;
  const view = state.view || (state.view = makeView(part));
  const defs = el("defs", {}, svg);
  const hatch = el("pattern", { id: "hatch", width: 8, height: 8, patternUnits: "userSpaceOnUse", patternTransform: "rotate(45)" }, defs);
  el("rect", { width: 8, height: 8, fill: "rgba(130,80,223,0.08)" }, hatch);
  el("line", { x1: 0, y1: 0, x2: 0, y2: 8, stroke: "#8250df", "stroke-width": 1.5 }, hatch);
  const marker = el("marker", { id: "arrow", viewBox: "0 0 10 10", refX: 9, refY: 5, markerWidth: 7, markerHeight: 7, orient: "auto-start-reverse" }, defs);
  el("path", { d: "M 0 0 L 10 5 L 0 10 z", fill: "#cf222e" }, marker);

  el("polygon", { class: "outline", points: part.vertices.map((v) => view.px(v).join(",")).join(" ") }, svg);
  for (const e of part.edges) {
    if (!e.usable) continue;
    const [a, b] = e.usable.map(view.px);
    el("line", { class: "usable", x1: a[0], y1: a[1], x2: b[0], y2: b[1] }, svg);
  }
  if (part.edges.length <= 60) {
    for (const e of part.edges) {
      const m = view.px([(e.start[0] + e.end[0]) / 2, (e.start[1] + e.end[1]) / 2]);
      const t = el("text", { class: "edge-label", x: m[0] + 3, y: m[1] - 3 }, svg);
      t.textContent = e.label;
    }
  }
  const c = view.px(part.center);
  el("line", { class: "centre", x1: c[0] - 7, y1: c[1], x2: c[0] + 7, y2: c[1] }, svg);
  el("line", { class: "centre", x1: c[0], y1: c[1] - 7, x2: c[0], y2: c[1] + 7 }, svg);

  state.zones.forEach((z, i) => {
    const a = view.px([z[0], z[3]]), b = view.px([z[2], z[1]]);
    const r = el("rect", { class: "zone", x: a[0], y: a[1], width: b[0] - a[0], height: b[1] - a[1], "data-zone": i }, svg);
    const title = el("title", {}, r);
    title.textContent = "keep-out zone (double-click to remove)";
    r.addEventListener("dblclick", (ev) => { ev.stopPropagation(); state.zones.splice(i, 1); solve(); });
  });

  const doc = state.result;
  if (doc && doc.form_closure) {
    doc.contacts.forEach((ct, i) => {
      if (!ct.point) return;
      const p = view.px(ct.point);
      const n = ct.normal;
      const len = view.arrow * view.s;
      el("line", { class: "normal", x1: p[0] - len * n[0], y1: p[1] + len * n[1], x2: p[0], y2: p[1], "marker-end": "url(#arrow)" }, svg);
      for (const f of ct.forces || []) {
        const g = Math.hypot(f[0], f[1]) || 1;
        el("line", { class: "cone", x1: p[0] - len * f[0] / g, y1: p[1] + len * f[1] / g, x2: p[0], y2: p[1] }, svg);
      }
      const label = el("text", { class: "contact-label", x: p[0] - 1.25 * len * n[0] - 6, y: p[1] + 1.25 * len * n[1] + 4 }, svg);
      label.textContent = ct.edge;
      const dot = el("circle", { class: `contact${ct.fixed ? " fixed" : ""}`, cx: p[0], cy: p[1], r: 7, "data-contact": i }, svg);
      const title = el("title", {}, dot);
      title.textContent = `${ct.edge}${ct.fixed ? " (fixed)" : ""}: drag along the outline to fix it`;
    });
  }
}

// --- the mouse: dragging a contact, drawing a zone -----------------------------------------

let gesture = null;

function onDown(event) {
  if (!state.part || state.part.kind !== "outline" || event.button !== 0) return;
  const target = event.target;
  const q = pointer(event);
  if (target.dataset && target.dataset.contact !== undefined) {
    const i = Number(target.dataset.contact);
    gesture = { kind: "contact", index: i, start: q, ghost: null, moved: false };
  } else if (target.dataset && target.dataset.zone !== undefined) {
    return;
  } else {
    gesture = { kind: "zone", start: q, rect: null };
  }
  $("drawing").setPointerCapture(event.pointerId);
  event.preventDefault();
}

function onMove(event) {
  if (!gesture) return;
  const q = pointer(event);
  const view = state.view;
  const svg = $("drawing");
  if (gesture.kind === "contact") {
    if (Math.hypot(q[0] - gesture.start[0], q[1] - gesture.start[1]) < 3) return;
    gesture.moved = true;
    const near = nearestOnOutline(view.part(q));
    if (!near) return;
    gesture.target = near.q;
    const p = view.px(near.q);
    if (!gesture.ghost) gesture.ghost = el("circle", { class: "ghost", r: 9 }, svg);
    gesture.ghost.setAttribute("cx", p[0]);
    gesture.ghost.setAttribute("cy", p[1]);
  } else {
    const [a, b] = [gesture.start, q];
    if (!gesture.rect) gesture.rect = el("rect", { class: "zone drawing" }, svg);
    gesture.rect.setAttribute("x", Math.min(a[0], b[0]));
    gesture.rect.setAttribute("y", Math.min(a[1], b[1]));
    gesture.rect.setAttribute("width", Math.abs(b[0] - a[0]));
    gesture.rect.setAttribute("height", Math.abs(b[1] - a[1]));
    gesture.end = q;
  }
}

function onUp(event) {
  if (!gesture) return;
  const g = gesture;
  gesture = null;
  const view = state.view;
  if (g.kind === "contact" && g.moved && g.target) {
    const contact = state.result.contacts[g.index];
    let replaced = false;
    if (contact.fixed) {  // moving a fixed locator: the one it is
      let best = -1, d = Infinity;
      state.fixed.forEach((p, k) => {
        const e = Math.hypot(p[0] - contact.point[0], p[1] - contact.point[1]);
        if (e < d) { d = e; best = k; }
      });
      if (best >= 0) { state.fixed[best] = g.target; replaced = true; }
    }
    if (!replaced) state.fixed.push(g.target);
    solve();
  } else if (g.kind === "zone" && g.end) {
    const a = view.part(g.start), b = view.part(g.end);
    if (Math.abs(g.end[0] - g.start[0]) > 4 && Math.abs(g.end[1] - g.start[1]) > 4) {
      state.zones.push([Math.min(a[0], b[0]), Math.min(a[1], b[1]), Math.max(a[0], b[0]), Math.max(a[1], b[1])]);
      solve();
      return;
    }
    render();
  } else {
    render();
  }
}

// --- files ---------------------------------------------------------------------------------

async function takeFile(file) {
  if (!file) return;
  state.file = file;
  state.fixed = [];
  state.zones = [];
  state.notes = [];
  $("part-name").textContent = file.name;
  $("views").innerHTML = "";
  $("solid-views").innerHTML = "";
  $("summary").innerHTML = "";
  delete $("summary").dataset.quality;
  if (await loadPart()) await solve();
}

function download(name, blob) {
  const a = document.createElement("a");
  a.href = URL.createObjectURL(blob);
  a.download = name;
  document.body.appendChild(a);
  a.click();
  setTimeout(() => { URL.revokeObjectURL(a.href); a.remove(); }, 1000);
}

function stem() {
  return (state.file ? state.file.name : "part").replace(/\.[^.]*$/, "");
}

function setup() {
  $("file").addEventListener("change", (e) => takeFile(e.target.files[0]));
  document.addEventListener("dragover", (e) => { e.preventDefault(); document.body.classList.add("dragging"); });
  document.addEventListener("dragleave", (e) => { if (!e.relatedTarget) document.body.classList.remove("dragging"); });
  document.addEventListener("drop", (e) => {
    e.preventDefault();
    document.body.classList.remove("dragging");
    if (e.dataTransfer && e.dataTransfer.files.length) takeFile(e.dataTransfer.files[0]);
  });
  for (const id of ["torque_scale", "contacts", "friction", "time_limit"]) {
    $(id).addEventListener("change", () => solve());
  }
  $("margin").addEventListener("change", async () => {
    if (!state.file) return;
    const fixed = state.fixed, zones = state.zones;
    if (await loadPart()) { state.fixed = fixed; state.zones = zones; await solve(); }
  });
  const svg = $("drawing");
  svg.addEventListener("pointerdown", onDown);
  svg.addEventListener("pointermove", onMove);
  svg.addEventListener("pointerup", onUp);
  svg.addEventListener("pointercancel", () => { gesture = null; render(); });
  $("download-json").onclick = () => {
    if (state.result) download(`${stem()}.json`, new Blob([JSON.stringify(state.result, null, 2)], { type: "application/json" }));
  };
  $("download-report").onclick = () => {
    if (!state.resultId) return;
    const a = document.createElement("a");
    a.href = `/api/results/${state.resultId}/report`;
    a.download = `${stem()}-report.html`;
    document.body.appendChild(a);
    a.click();
    a.remove();
  };
  $("clear").onclick = () => { state.fixed = []; state.zones = []; solve(); };
  window.addEventListener("pagehide", () => {
    navigator.sendBeacon && navigator.sendBeacon("/api/cancel", (() => { const f = new FormData(); f.append("tab", state.tab); return f; })());
  });
  fetch("/api/settings").then((r) => r.json()).then((s) => { $("time_limit").value = s.time_limit; }).catch(() => {});
  render();
}

setup();
