// cdpr-tmd explore: the page's script (no library, no CDN). Every control is an
// element whose name is its configuration key; readouts carry data-out, errors data-error.
"use strict";

const SVGNS = "http://www.w3.org/2000/svg";
const state = { seq: 0, shown: 0, last: null, jobs: {}, timer: null, anim: null };

function $(sel) { return document.querySelector(sel); }

async function api(path, body) {
  const opt = body === undefined ? {} : {
    method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body),
  };
  const r = await fetch(path, opt);
  return r;
}

function values() {
  // only the controls shown: a hidden one (a load kind not chosen) changes nothing
  const out = {};
  for (const el of document.querySelectorAll("#form [name]")) {
    if (!el.closest(".control").hidden) out[el.name] = el.value;
  }
  return out;
}

function showControls() {
  // a load's own keys only for the kinds that use them (visible_when from /api/init)
  for (const row of document.querySelectorAll("#form .control[data-when]")) {
    const [key, kinds] = JSON.parse(row.dataset.when);
    const sel = document.querySelector(`#form [name="${key}"]`);
    row.hidden = !(sel && kinds.includes(sel.value));
  }
}

function buildForm(init) {
  const form = $("#form");
  for (const c of init.controls) {
    const row = document.createElement("div");
    row.className = "control";
    const label = document.createElement("label");
    label.textContent = c.label;
    label.htmlFor = "c-" + c.key;
    let input;
    if (c.kind === "choice") {
      input = document.createElement("select");
      for (const v of init.choices[c.key]) {
        const o = document.createElement("option");
        o.value = v; o.textContent = v;
        input.appendChild(o);
      }
    } else {
      input = document.createElement("input");
      input.type = "text";
      input.inputMode = "decimal";
      input.spellcheck = false;
    }
    input.name = c.key;
    input.id = "c-" + c.key;
    input.value = init.values[c.key];
    input.title = c.key;
    const unit = document.createElement("span");
    unit.className = "unit";
    unit.textContent = c.unit;
    const err = document.createElement("div");
    err.className = "error";
    err.setAttribute("data-error", c.key);
    err.setAttribute("role", "alert");
    if (c.visible_when) row.dataset.when = JSON.stringify(c.visible_when);
    row.append(label, input, unit, err);
    form.appendChild(row);
    input.addEventListener("input", () => schedule(250));
    input.addEventListener("change", () => { showControls(); schedule(0); });
  }
  showControls();
  form.addEventListener("submit", (e) => { e.preventDefault(); schedule(0); });
}

function schedule(ms) {
  clearTimeout(state.timer);
  state.timer = setTimeout(update, ms);
}

function num(v) { return v === null || v === undefined ? "n/a" : String(v); }
function short(v, d = 4) { return v === null || v === undefined ? "n/a" : Number(v).toPrecision(d); }

function showErrors(errors, general) {
  for (const el of document.querySelectorAll("[data-error]")) {
    const key = el.getAttribute("data-error");
    const msg = key === "general" ? (general || "") : (errors[key] || "");
    el.textContent = msg;
    const input = document.querySelector(`#form [name="${key}"]`);
    if (input) input.setAttribute("aria-invalid", msg ? "true" : "false");
  }
}

async function update() {
  const seq = ++state.seq;
  document.body.dataset.busy = "1";
  const t0 = performance.now();
  let res;
  try {
    const r = await api("/api/evaluate", { values: values() });
    res = await r.json();
  } catch (e) {
    res = { ok: false, errors: {}, error: "the explorer's server does not answer (" + e + ")" };
  }
  if (seq !== state.seq) return; // a newer change is on its way
  const ms = performance.now() - t0;
  showErrors(res.errors || {}, res.error);
  if (res.ok) {
    state.last = res;
    show(res);
    $('[data-out="update_ms"]').textContent = ms.toFixed(1);
    startMaps();
  }
  document.body.dataset.updateMs = ms.toFixed(3);
  document.body.dataset.updates = String(Number(document.body.dataset.updates) + 1);
  document.body.dataset.ok = res.ok ? "1" : "0";
  document.body.dataset.busy = "0";
}

function show(res) {
  $('[data-out="settling_time"]').textContent = res.settled ? num(res.settling_time) : "not settled";
  $('[data-out="peak"]').textContent = num(res.peak);
  $('[data-out="stroke"]').textContent = num(res.stroke);
  $('[data-out="band"]').textContent = num(res.band);
  $('[data-out="status"]').textContent = res.status;
  $('[data-out="command"]').textContent = res.command;
  const items = (list) => list.map((s) => { const li = document.createElement("li"); li.textContent = s; return li; });
  const w = $('[data-out="warnings"]');
  w.replaceChildren(...items(res.warnings));
  // a load other than the impulse: its metrics (as simulate --json gives them)
  for (const row of document.querySelectorAll("[data-load-readout]")) row.hidden = !res.loads;
  for (const k of ["rms_z1", "rms_acceleration", "steady_amplitude", "residual_settling_time"]) {
    $(`[data-out="${k}"]`).textContent = res.loads ? num(res.loads[k]) : "";
  }
  $('[data-out="load_notes"]').replaceChildren(...items(res.loads ? res.loads.notes : []));
  drawResponse(res);
  drawLinear(res.linear);
  drawFrame(res, 0);
}

// -- the response chart (SVG) ------------------------------------------------------------
function el(name, attrs, parent) {
  const e = document.createElementNS(SVGNS, name);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}

function path(xs, ys, sx, sy) {
  let d = "";
  for (let i = 0; i < xs.length; i++) {
    if (ys[i] === null) continue;
    d += (d ? "L" : "M") + sx(xs[i]).toFixed(1) + "," + sy(ys[i]).toFixed(1);
  }
  return d;
}

function drawResponse(res) {
  const svg = $("#response");
  svg.replaceChildren();
  const W = 720, H = 260, L = 60, R = 10, T = 10, B = 30;
  const t = res.t, tmax = t[t.length - 1] || 1;
  let ymax = Math.max(res.peak || 0, 1e-12);
  if (res.z2) for (const v of res.z2) if (v !== null) ymax = Math.max(ymax, Math.abs(v));
  const sx = (x) => L + (W - L - R) * x / tmax;
  const sy = (y) => T + (H - T - B) * (0.5 - y / (2.2 * ymax));
  el("line", { x1: L, x2: W - R, y1: sy(0), y2: sy(0), stroke: "#ccc" }, svg);
  for (const s of [1, -1]) {
    el("line", { x1: L, x2: W - R, y1: sy(s * res.band), y2: sy(s * res.band), stroke: "#2a9d8f", "stroke-dasharray": "4 3" }, svg);
  }
  if (res.z2) el("path", { d: path(t, res.z2, sx, sy), fill: "none", stroke: "#e76f51", "stroke-width": 1 }, svg);
  el("path", { d: path(t, res.z1, sx, sy), fill: "none", stroke: "#1f3b57", "stroke-width": 1.3 }, svg);
  if (res.settled) {
    el("line", { x1: sx(res.settling_time), x2: sx(res.settling_time), y1: T, y2: H - B, stroke: "#2a9d8f" }, svg);
  }
  state.cursor = el("line", { x1: L, x2: L, y1: T, y2: H - B, stroke: "#999", visibility: "hidden" }, svg);
  state.sx = sx;
  for (let i = 0; i <= 5; i++) {
    const x = tmax * i / 5;
    el("text", { x: sx(x), y: H - 10, "text-anchor": "middle", "font-size": 11 }, svg).textContent = x.toPrecision(3) + " s";
  }
  for (const y of [ymax, 0, -ymax]) {
    el("text", { x: L - 4, y: sy(y) + 4, "text-anchor": "end", "font-size": 11 }, svg).textContent = y.toExponential(1);
  }
  const legend = [["z1 (m)", "#1f3b57"], ["z2 (m)", "#e76f51"], ["band", "#2a9d8f"]];
  legend.forEach(([name, c], i) => {
    el("text", { x: W - R - 200 + 70 * i, y: T + 12, fill: c, "font-size": 12 }, svg).textContent = name;
  });
}

function drawLinear(lin) {
  const box = $('[data-out="linear"]');
  box.replaceChildren();
  if (!lin || lin.unavailable && !lin.tunings) {
    box.textContent = lin ? lin.unavailable : "";
    return;
  }
  const p = document.createElement("p");
  p.textContent = `platform alone: ${short(lin.natural_frequency_hz)} Hz; mass ratio ${short(lin.mass_ratio)}`;
  box.appendChild(p);
  const table = document.createElement("table");
  const head = table.insertRow();
  for (const h of ["tuning", "k_a (N/m)", "b_a (N s/m)", ""]) {
    const th = document.createElement("th"); th.textContent = h; head.appendChild(th);
  }
  for (const [name, tu] of Object.entries(lin.tunings || {})) {
    const row = table.insertRow();
    row.setAttribute("data-tuning", name);
    row.insertCell().textContent = name === "h2" ? "H2" : "Den Hartog";
    row.insertCell().textContent = short(tu.stiffness, 6);
    row.insertCell().textContent = short(tu.damping, 6);
    const b = document.createElement("button");
    b.type = "button"; b.textContent = "use";
    b.addEventListener("click", () => {
      $('#form [name="tmd.stiffness"]').value = String(tu.stiffness);
      $('#form [name="tmd.damping"]').value = String(tu.damping);
      schedule(0);
    });
    row.insertCell().appendChild(b);
  }
  box.appendChild(table);
  const eig = document.createElement("p");
  const fmt = (pairs) => pairs.map(([re, im]) => `${short(re)} ${im < 0 ? "-" : "+"} ${short(Math.abs(im))}i`).join(", ");
  eig.textContent = "eigenvalues (1/s) with TMD: " + fmt(lin.eigenvalues.with_tmd) +
    "; without: " + fmt(lin.eigenvalues.without_tmd);
  box.appendChild(eig);
}

// -- the animation (side view, SVG) ---------------------------------------------------------
function drawFrame(res, i) {
  const svg = $("#anim");
  svg.replaceChildren();
  const W = 360, H = 200, cx = W / 2, cy = H / 2;
  const peak = Math.max(res.peak || 0, 1e-12);
  const mag = 60 / peak; // pixels per metre: the peak is 60 px
  const z1 = res.z1[i] || 0, z2 = res.z2 ? (res.z2[i] || 0) : null;
  const y1 = cy - z1 * mag;
  for (const ax of [20, W - 20]) {
    el("rect", { x: ax - 6, y: cy - 30, width: 12, height: 60, fill: "#888" }, svg);
    el("line", { x1: ax, y1: cy, x2: cx + (ax < cx ? -30 : 30), y2: y1, stroke: "#444", "stroke-width": 1.5 }, svg);
  }
  el("rect", { x: cx - 30, y: y1 - 6, width: 60, height: 12, fill: "#1f3b57" }, svg);
  if (z2 !== null) {
    const y2 = cy - 40 - z2 * mag;
    el("line", { x1: cx, y1: y1 - 6, x2: cx, y2: y2 + 8, stroke: "#e76f51", "stroke-dasharray": "3 2" }, svg);
    el("rect", { x: cx - 10, y: y2 - 8, width: 20, height: 16, fill: "#e76f51" }, svg);
  }
  const scale = (mag * 1.0).toPrecision(3);
  el("text", { x: 8, y: H - 8, "font-size": 11 }, svg).textContent =
    `t = ${res.t[i].toFixed(3)} s; out-of-plane motion drawn at ${scale} px/m (peak = 60 px)`;
  if (state.cursor && state.sx) {
    const x = state.sx(res.t[i]);
    state.cursor.setAttribute("x1", x); state.cursor.setAttribute("x2", x);
    state.cursor.setAttribute("visibility", i ? "visible" : "hidden");
  }
}

function play() {
  const res = state.last;
  if (!res) return;
  cancelAnimationFrame(state.anim);
  const t0 = performance.now(), tmax = res.t[res.t.length - 1];
  const step = () => {
    const t = (performance.now() - t0) / 1000;
    let i = res.t.findIndex((v) => v >= t);
    if (i < 0) i = res.t.length - 1;
    drawFrame(res, i);
    if (t < tmax && state.last === res) state.anim = requestAnimationFrame(step);
  };
  state.anim = requestAnimationFrame(step);
}

// -- background maps (canvas) ---------------------------------------------------------------
function startMaps() {
  for (const kind of ["settling", "workspace"]) startMap(kind);
}

async function startMap(kind) {
  const r = await api("/api/map", { kind, values: values() });
  const res = await r.json();
  const note = document.querySelector(`[data-map-note="${kind}"]`);
  if (!res.ok) { note.textContent = res.error; return; }
  state.jobs[kind] = res.job;
  poll(kind, res.job);
}

async function poll(kind, id) {
  if (state.jobs[kind] !== id) return;
  const r = await fetch("/api/job/" + id);
  const job = await r.json();
  if (state.jobs[kind] !== id) return;
  const bar = document.querySelector(`[data-progress="${kind}"]`);
  const note = document.querySelector(`[data-map-note="${kind}"]`);
  bar.max = job.total; bar.value = job.done;
  note.textContent = job.finished ? (job.error || (job.result.cached ? "cached" : "done"))
    : `${job.done} / ${job.total} simulations`;
  if (job.finished) {
    if (job.result && kind === "optimize") applyOptimum(job.result, note);
    else if (job.result) drawMap(kind, job.result);
    document.body.setAttribute("data-map-" + kind, job.error ? "error" : "done");
    return;
  }
  document.body.setAttribute("data-map-" + kind, "running");
  setTimeout(() => poll(kind, id), 250);
}

function color(f) { // f in [0, 1]: dark blue (fast) to yellow (slow)
  const a = [[31, 59, 87], [42, 157, 143], [233, 196, 106], [231, 111, 81]];
  const x = Math.min(Math.max(f, 0), 1) * (a.length - 1), k = Math.min(Math.floor(x), a.length - 2), u = x - k;
  return `rgb(${a[k].map((c, j) => Math.round(c + (a[k + 1][j] - c) * u)).join(",")})`;
}

function drawMap(kind, m) {
  const cv = document.getElementById("map-" + kind), g = cv.getContext("2d");
  const W = cv.width, H = cv.height, L = 50, B = 34, T = 8, R = 8;
  g.clearRect(0, 0, W, H);
  const [a, b] = m.axes, z = m.settling_time;
  let lo = Infinity, hi = -Infinity;
  for (const row of z) for (const v of row) if (v !== null) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
  const cw = (W - L - R) / b.length, ch = (H - T - B) / a.length;
  for (let i = 0; i < a.length; i++) for (let j = 0; j < b.length; j++) {
    const v = z[i][j];
    g.fillStyle = v === null ? "#ddd" : color(hi > lo ? (v - lo) / (hi - lo) : 0);
    g.fillRect(L + j * cw, H - B - (i + 1) * ch, Math.ceil(cw), Math.ceil(ch));
  }
  const span = (arr) => (arr.length > 1 ? arr[arr.length - 1] - arr[0] : 1);
  const px = (v) => L + cw / 2 + (b.length > 1 ? (v - b[0]) / span(b) * (W - L - R - cw) : 0);
  const py = (v) => H - B - ch / 2 - (a.length > 1 ? (v - a[0]) / span(a) * (H - T - B - ch) : 0);
  g.strokeStyle = "#fff"; g.lineWidth = 2;
  g.beginPath(); g.arc(px(m.marker[1]), py(m.marker[0]), 6, 0, 2 * Math.PI); g.stroke();
  g.fillStyle = "#222"; g.font = "11px sans-serif";
  g.fillText(`${m.axis_names[1]}: ${short(b[0], 3)} .. ${short(b[b.length - 1], 3)}`, L, H - 18);
  g.fillText(`${m.axis_names[0]}: ${short(a[0], 3)} .. ${short(a[a.length - 1], 3)} (up)`, L, H - 5);
  g.fillText(`${short(lo, 3)} s`, 2, H - B);
  g.fillText(`${short(hi, 3)} s`, 2, T + 10);
}

async function optimize() {
  const r = await api("/api/optimize", { values: values() });
  const res = await r.json();
  if (!res.ok) { showErrors({}, res.error); return; }
  state.jobs.optimize = res.job;
  poll("optimize", res.job);
}

function applyOptimum(res, note) {
  $('#form [name="tmd.stiffness"]').value = String(res.tmd.stiffness);
  $('#form [name="tmd.damping"]').value = String(res.tmd.damping);
  note.textContent = `optimum at this mass: k_a = ${short(res.tmd.stiffness, 6)} N/m, ` +
    `b_a = ${short(res.tmd.damping, 6)} N s/m, settling ${short(res.objective)} s ` +
    `(from ${short(res.start)} s)` + (res.stroke_ok ? "" : "; stroke above optimize.max_stroke");
  schedule(0);
}

// -- buttons ----------------------------------------------------------------------------
async function exportToml() {
  const r = await api("/api/export", { values: values() });
  if (!r.ok) { showErrors({}, (await r.json()).error); return; }
  const blob = await r.blob();
  const a = document.createElement("a");
  a.href = URL.createObjectURL(blob);
  a.download = "case.toml";
  document.body.appendChild(a); a.click(); a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
}

async function copyCommand() {
  const text = $("#command").textContent;
  try {
    await navigator.clipboard.writeText(text);
    $("#copied").textContent = "copied";
  } catch (e) {
    const range = document.createRange();
    range.selectNodeContents($("#command"));
    getSelection().removeAllRanges(); getSelection().addRange(range);
    $("#copied").textContent = "selected: press Ctrl+C to copy";
  }
}

async function main() {
  const init = await (await api("/api/init")).json();
  buildForm(init);
  $("#command").textContent = init.base_command;
  $("#export").addEventListener("click", exportToml);
  $("#copy").addEventListener("click", copyCommand);
  $("#play").addEventListener("click", play);
  $("#optimize").addEventListener("click", optimize);
  await update();
}

document.addEventListener("DOMContentLoaded", main);
