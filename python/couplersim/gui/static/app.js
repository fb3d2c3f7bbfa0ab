// couplersim GUI: the page talks only to this server's /api (see docs/gui.md).
"use strict";

const $ = (sel, root = document) => root.querySelector(sel);
const $$ = (sel, root = document) => Array.from(root.querySelectorAll(sel));
const el = (tag, attrs = {}, ...children) => {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === null || v === undefined || v === false) continue;
    if (k === "class") e.className = v;
    else if (k === "text") e.textContent = v;
    else if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
    else e.setAttribute(k, v === true ? "" : v);
  }
  for (const c of children.flat()) if (c !== null && c !== undefined) e.append(c instanceof Node ? c : String(c));
  return e;
};

class ApiError extends Error {
  constructor(status, detail) {
    super((detail && detail.message) || `HTTP ${status}`);
    this.status = status;
    this.detail = detail || {};
  }
}

async function api(method, path, body, { form } = {}) {
  const opts = { method, headers: {} };
  if (form) opts.body = form;
  else if (body !== undefined) { opts.body = JSON.stringify(body); opts.headers["Content-Type"] = "application/json"; }
  const r = await fetch(path, opts);
  const ct = r.headers.get("content-type") || "";
  const data = ct.includes("json") ? await r.json() : await r.text();
  if (!r.ok) throw new ApiError(r.status, typeof data === "object" ? data.detail : { message: String(data) });
  return data;
}

// A save the server refuses because the name is taken (409, exists) is asked about, then
// repeated with overwrite; null when the user keeps the existing one.
async function saveAsking(path, body, what) {
  try { return await api("PUT", path, body); } catch (e) {
    if (e.status !== 409 || !(e.detail && e.detail.exists)) throw e;
    if (!confirm(`${what} exists. Replace it?`)) return null;
    return await api("PUT", path + "?overwrite=true", body);
  }
}

function toast(msg, ms = 4000) {
  const t = $("#toast");
  t.textContent = msg;
  t.classList.remove("hidden");
  clearTimeout(toast._t);
  toast._t = setTimeout(() => t.classList.add("hidden"), ms);
}

const fmt = (v, d = 1) => (v === null || v === undefined || Number.isNaN(v)) ? "—" : Number(v).toFixed(d);
const PLOT_CONFIG = { responsive: true, displaylogo: false, showLink: false, sendData: false };
const layout = (xt, yt, extra = {}) => Object.assign({
  margin: { l: 60, r: 10, t: 10, b: 45 }, xaxis: { title: { text: xt }, zeroline: false }, yaxis: { title: { text: yt }, zeroline: false },
  legend: { font: { size: 10 } }, hovermode: "closest",
}, extra);
const PALETTE = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"];

// ====================================================================== state
const S = {
  doc: null, form: "consist", options: null, validateTimer: null, validSeq: 0,
  runs: [], watch: null, resultsRun: null, item: null, checkTimer: null,
};

// ====================================================================== tabs
function showTab(name) {
  $$("#tabs button").forEach(b => b.classList.toggle("active", b.dataset.tab === name));
  $$(".tab").forEach(s => s.classList.toggle("hidden", s.id !== `tab-${name}`));
  if (name === "results" || name === "compare") fillRunSelects();
  window.dispatchEvent(new Event("resize"));
}
$$("#tabs button").forEach(b => b.addEventListener("click", () => showTab(b.dataset.tab)));

// ====================================================================== paths in the document
function parsePath(key) {
  const out = [];
  for (const part of key.split(".")) {
    const m = part.match(/^([^\[]+)((\[\d+\])*)$/);
    if (!m) { out.push(part); continue; }
    out.push(m[1]);
    for (const idx of (m[2].match(/\d+/g) || [])) out.push(Number(idx));
  }
  return out;
}
function getPath(obj, key) {
  let o = obj;
  for (const p of parsePath(key)) { if (o === null || o === undefined) return undefined; o = o[p]; }
  return o;
}
function setPath(obj, key, value) {
  const ps = parsePath(key);
  let o = obj;
  for (let i = 0; i < ps.length - 1; i++) {
    if (o[ps[i]] === undefined || o[ps[i]] === null || typeof o[ps[i]] !== "object") o[ps[i]] = typeof ps[i + 1] === "number" ? [] : {};
    o = o[ps[i]];
  }
  const last = ps[ps.length - 1];
  if (value === undefined) delete o[last]; else o[last] = value;
}
function inputValue(input) {
  const t = input.dataset.type;
  if (t === "bool") return input.checked;
  const v = input.value.trim();
  if (v === "") return undefined;
  if (t === "number" || t === "carmass") { const n = Number(v); return Number.isFinite(n) ? n : v; }
  return v;
}

// ====================================================================== scenario: open
async function loadExamples() {
  const ex = await api("GET", "/api/examples");
  const sel = $("#example-select");
  sel.replaceChildren(...ex.map(e => el("option", { value: e.id, title: e.title, text: `${e.folder.split("/").pop()}/${e.name}` })));
  const heavy = ex.find(e => e.name === "heavy_collision_25kmh");
  if (heavy) sel.value = heavy.id;
  await loadSaved();
}
async function loadSaved() {
  const saved = await api("GET", "/api/scenarios");
  $("#saved-select").replaceChildren(el("option", { value: "", text: saved.length ? "—" : "(none saved)" }), ...saved.map(s => el("option", { value: s.name, text: s.name })));
}
async function loadOptions() {
  S.options = await api("GET", "/api/scenario/options");
}
function openScenario(res, savedAs = null) {
  S.savedAs = savedAs;  // the saved scenario opened (saving it again asks nothing)
  S.doc = res.doc;
  S.form = res.form;
  $("#scenario-error").classList.add("hidden");
  $("#toml-text").value = res.toml;
  if (res.form === "explicit") {
    $("#scenario-form").classList.add("hidden");
    $("#explicit-editor").classList.remove("hidden");
    $("#toml-text").classList.remove("hidden");
    $("#explicit-editor").append($("#toml-text"));
    $("#explicit-editor").append($("#scenario-actions"), $("#scenario-warnings"), $("#scenario-run"));
  } else {
    $("#explicit-editor").classList.add("hidden");
    $("#scenario-form").classList.remove("hidden");
    $("#scenario-form").append($("#scenario-actions"), $("#scenario-warnings"), $("#scenario-run"));
    $("#tab-scenario").append($("#toml-text"));
    $("#toml-text").classList.toggle("hidden", !S.showToml);
    fillForm();
  }
  $("#save-name").value = (S.doc && S.doc.name) || "scenario";
  showValidation(res.error ? { error: res.error } : null, res.description);
}
$("#open-example").addEventListener("click", async () => {
  try { openScenario(await api("GET", "/api/examples/" + $("#example-select").value)); }
  catch (e) { banner(e.message); }
});
$("#open-saved").addEventListener("click", async () => {
  const n = $("#saved-select").value;
  if (!n) return;
  try { openScenario(await api("GET", "/api/scenarios/" + encodeURIComponent(n)), n); }
  catch (e) { banner(e.message); }
});
$("#upload-scenario").addEventListener("change", async (ev) => {
  const f = ev.target.files[0];
  if (!f) return;
  const fd = new FormData();
  fd.append("file", f);
  try { openScenario(await api("POST", "/api/scenario/upload", undefined, { form: fd })); }
  catch (e) { banner(e.message); }
  ev.target.value = "";
});
function banner(msg) {
  const b = $("#scenario-error");
  b.textContent = msg;
  b.classList.toggle("hidden", !msg);
}

// ====================================================================== scenario: form
function opts(names, current, { none } = {}) {
  const list = [...(names || [])];
  if (current && !list.includes(current)) list.push(current);
  const o = list.map(n => el("option", { value: n, text: n, selected: n === current }));
  if (none) o.unshift(el("option", { value: "", text: none, selected: !current }));
  return o;
}
function fillForm() {
  const d = S.doc;
  for (const input of $$("#scenario-form fieldset [data-key]")) {
    if (input.closest("#trains")) continue;
    const v = getPath(d, input.dataset.key);
    if (input.tagName === "SELECT" && input.classList.contains("opt-assemblies")) input.replaceChildren(...opts(S.options.assemblies, v, { none: "—" }));
    if (input.dataset.type === "bool") input.checked = !!v;
    else input.value = (v === undefined || v === null) ? "" : String(v);
  }
  renderTrains();
  updateVisibility();
}
function updateVisibility() {
  const kind = getPath(S.doc, "collision.kind");
  const method = getPath(S.doc, "solver.method") || "dopri5";
  $$(".rig-only").forEach(e => e.classList.toggle("hidden", kind !== "mass_to_rig"));
  $("#trains").classList.toggle("hidden", kind === "mass_to_rig");
  $$(".rk4-only").forEach(e => e.classList.toggle("hidden", method !== "rk4"));
  $$(".dopri-only").forEach(e => e.classList.toggle("hidden", method !== "dopri5"));
}
function movingTrain() {
  const m = getPath(S.doc, "collision.moving");
  return m || ((S.doc.trains || [])[0] || {}).name;
}
function carType(entry) { return typeof entry === "string" ? entry : (entry && entry.type) || ""; }
// a car's own mass, t, from either unit the files accept (mass_t or mass_kg)
function carMass(entry) {
  if (!(entry && typeof entry === "object")) return "";
  if (entry.mass_t !== undefined) return entry.mass_t;
  return typeof entry.mass_kg === "number" ? entry.mass_kg / 1000 : "";
}
function typeMass(type) {
  const t = (S.options.car_types || []).find(c => c.name === type);
  return t ? t.mass_t : null;
}
function renderTrains() {
  const box = $("#trains");
  box.replaceChildren();
  (S.doc.trains || []).forEach((t, i) => {
    const k = (s) => `trains[${i}].${s}`;
    const cars = t.cars || [];
    const field = (label, input) => el("div", { class: "field" }, el("label", { text: label }), input, el("div", { class: "err" }));
    const sel = (key, names, none) => el("select", { "data-key": k(key), "data-type": "text" }, ...opts(names, t[key], { none }));
    const braked = el("input", { type: "checkbox", "data-key": k("braked"), "data-type": "bool" });
    braked.checked = !!t.braked;
    const count = el("input", { type: "number", min: 1, step: 1, value: cars.length, "data-key": k("cars"), "data-type": "count", class: "car-count" });
    const rows = cars.map((c, j) => {
      const type = el("select", { "data-key": `trains[${i}].cars[${j}]`, "data-type": "cartype" }, ...opts(S.options.car_types.map(c => c.name), carType(c), { none: "(no type)" }));
      const tm = typeMass(carType(c));
      const mass = el("input", { type: "number", step: "any", value: carMass(c), placeholder: tm !== null ? fmt(tm, 4) : "", "data-key": `trains[${i}].cars[${j}].mass_t`, "data-type": "carmass" });
      const at = (t.intermediate_coupler_at || {})[String(j + 1)];
      const coupler = j < cars.length - 1
        ? el("select", { "data-key": `trains[${i}].intermediate_coupler_at.${j + 1}`, "data-type": "coupler_at" }, ...opts(S.options.couplers, at, { none: "(train's intermediate coupler)" }))
        : null;
      return el("tr", {}, el("td", { text: `${t.name || "?"}${j + 1}` }), el("td", {}, type, el("div", { class: "err" })), el("td", {}, mass, el("div", { class: "err" })),
        el("td", {}, coupler, coupler ? el("div", { class: "err" }) : null));
    });
    const fs = el("fieldset", { class: "train" },
      el("legend", { text: `Train ${t.name || i + 1}` + (t.name === movingTrain() ? " (moving)" : " (standing)") }),
      field("name", el("input", { value: t.name || "", "data-key": k("name"), "data-type": "text", size: 6 })),
      field("number of cars", count),
      field("braked", braked),
      field("friction curve", sel("friction", S.options.friction, "—")),
      field("end coupler", sel("end_coupler", S.options.couplers, "(none: body ends meet)")),
      field("intermediate coupler", sel("intermediate_coupler", S.options.couplers, "—")),
      el("table", { class: "data cars" }, el("thead", {}, el("tr", {}, el("th", { text: "car" }), el("th", { text: "type" }), el("th", { text: "mass, t (blank: the type's)" }), el("th", { text: "coupler to the next car" }))), el("tbody", {}, rows)),
    );
    box.append(fs);
  });
}
function onFormInput(ev) {
  const input = ev.target.closest("[data-key]");
  if (!input || !S.doc) return;
  const key = input.dataset.key, t = input.dataset.type;
  if (t === "count") {
    const n = Math.max(1, Math.min(500, parseInt(input.value, 10) || 1));
    const train = getPath(S.doc, key.replace(/\.cars$/, ""));
    const cars = train.cars || (train.cars = []);
    while (cars.length < n) cars.push(cars.length ? JSON.parse(JSON.stringify(cars[cars.length - 1])) : (S.options.car_types[0] || {}).name);
    cars.length = n;
    if (train.intermediate_coupler_at) {
      for (const k of Object.keys(train.intermediate_coupler_at)) if (Number(k) >= n) delete train.intermediate_coupler_at[k];
      if (!Object.keys(train.intermediate_coupler_at).length) delete train.intermediate_coupler_at;
    }
    renderTrains();
  } else if (t === "cartype" || t === "carmass") {
    const carKey = t === "cartype" ? key : key.replace(/\.mass_t$/, "");
    const entry = getPath(S.doc, carKey);
    const type = t === "cartype" ? inputValue(input) : carType(entry);
    const mass = t === "carmass" ? inputValue(input) : (carMass(entry) === "" ? undefined : carMass(entry));
    let v;
    if (mass === undefined) v = type || {};
    else { v = {}; if (type) v.type = type; v.mass_t = mass; }  // (a mass_kg given becomes mass_t)
    setPath(S.doc, carKey, v);
    if (t === "cartype") renderTrains();
  } else if (t === "coupler_at") {
    const m = key.match(/^trains\[(\d+)\]\.intermediate_coupler_at\.(\d+)$/);
    const train = S.doc.trains[Number(m[1])];
    const at = Object.assign({}, train.intermediate_coupler_at || {});
    const v = inputValue(input);
    if (v === undefined) delete at[m[2]]; else at[m[2]] = v;
    if (Object.keys(at).length) train.intermediate_coupler_at = at; else delete train.intermediate_coupler_at;
  } else {
    setPath(S.doc, key, inputValue(input));
    if (key === "collision.kind" || key === "solver.method") updateVisibility();
    if (/^trains\[\d+\]\.name$/.test(key)) renderTrains();
  }
  scheduleValidate();
}
$("#scenario-form").addEventListener("input", onFormInput);
$("#scenario-form").addEventListener("change", (ev) => { if (ev.target.tagName === "SELECT" || ev.target.type === "checkbox") onFormInput(ev); });
$("#toml-text").addEventListener("input", () => { if (S.form === "explicit") scheduleValidate(); });

function scenarioBody() {
  return S.form === "explicit" ? { toml: $("#toml-text").value } : { doc: S.doc };
}
function scheduleValidate() {
  clearTimeout(S.validateTimer);
  S.validateTimer = setTimeout(validateNow, 350);
}
async function validateNow() {
  const seq = ++S.validSeq;
  $("#scenario-status").textContent = "checking …";
  try {
    const res = await api("POST", "/api/scenario/validate", scenarioBody());
    if (seq !== S.validSeq) return true;
    if (S.form !== "explicit") $("#toml-text").value = res.toml;
    showValidation(null, res.description);
    return true;
  } catch (e) {
    if (seq !== S.validSeq) return false;
    showValidation(e.detail && e.detail.error ? e.detail : { error: { message: e.message } }, null);
    return false;
  }
}
function clearFieldErrors() {
  $$("#tab-scenario .invalid").forEach(e => e.classList.remove("invalid"));
  $$("#tab-scenario .err").forEach(e => { e.textContent = ""; });
}
function fieldFor(key) {
  if (!key) return null;
  let best = null, bestLen = -1;
  for (const input of $$("#scenario-form [data-key]")) {
    if (input.offsetParent === null) continue;
    const dk = input.dataset.key;
    if (key === dk) return input;
    if ((key.startsWith(dk + ".") || key.startsWith(dk + "[")) && dk.length > bestLen) { best = input; bestLen = dk.length; }
  }
  return best;
}
function shortError(err) {
  let s = "";
  if (err.value_text !== undefined && err.value_text !== null) s += `${err.value_text}: `;
  s += err.reason || "";
  if (err.expected && !(err.reason || "").includes(err.expected)) s += `${s ? "; " : ""}expected ${err.expected}`;
  if (err.matches && err.matches.length) s += ` (did you mean ${err.matches.map(m => `'${m}'`).join(" or ")}?)`;
  return s || err.message;
}
function showValidation(detail, desc) {
  clearFieldErrors();
  banner("");
  const status = $("#scenario-status");
  const warn = $("#scenario-warnings");
  warn.replaceChildren();
  if (detail && detail.error) {
    const err = detail.error;
    const input = S.form === "consist" ? fieldFor(err.field) : null;
    if (input) {
      input.classList.add("invalid");
      const box = input.parentElement.querySelector(".err");
      if (box) box.textContent = shortError(err);
    } else banner(err.message);
    status.textContent = "invalid: " + err.message;
    status.className = "err";
    $("#run-btn").disabled = true;
    return;
  }
  $("#run-btn").disabled = false;
  if (desc) {
    const trains = desc.trains.map(t => `${t.name ? t.name + ": " : ""}${t.cars} car${t.cars === 1 ? "" : "s"}${t.moving ? " (moving)" : ""}${t.braked ? ", braked" : ""}`).join("; ");
    status.textContent = `valid — ${desc.cars} cars, ${desc.interfaces.length} interfaces${trains ? " (" + trains + ")" : ""}`;
    status.className = "ok";
    for (const w of desc.warnings || []) warn.append(el("li", { text: "warning: " + w }));
  }
}
$("#validate-btn").addEventListener("click", validateNow);
$("#toggle-toml").addEventListener("click", () => {
  S.showToml = !S.showToml;
  if (S.form !== "explicit") $("#toml-text").classList.toggle("hidden", !S.showToml);
  $("#toggle-toml").textContent = S.showToml ? "Hide TOML" : "Show TOML";
});
$("#save-btn").addEventListener("click", async () => {
  const name = $("#save-name").value.trim();
  try {
    const path = "/api/scenarios/" + encodeURIComponent(name);
    const r = name === S.savedAs ? await api("PUT", path + "?overwrite=true", scenarioBody())
                                 : await saveAsking(path, scenarioBody(), `A saved scenario '${name}'`);
    if (!r) return;
    S.savedAs = name;
    toast(`saved ${r.file}`);
    await loadSaved();
  } catch (e) { showValidation(e.detail && e.detail.error ? e.detail : null, null); if (!(e.detail && e.detail.error)) banner(e.message); }
});
$("#download-btn").addEventListener("click", async () => {
  const name = ($("#save-name").value.trim() || "scenario") + ".toml";
  const r = await fetch("/api/scenario/download?filename=" + encodeURIComponent(name), { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(scenarioBody()) });
  if (!r.ok) { const d = await r.json(); showValidation(d.detail, null); return; }
  const blob = await r.blob();
  const a = el("a", { href: URL.createObjectURL(blob), download: name });
  document.body.append(a); a.click(); a.remove();
});
$("#run-btn").addEventListener("click", async () => {
  if (!(await validateNow())) return;
  try {
    const run = await api("POST", "/api/runs", scenarioBody());
    S.watch = run.id;
    $("#scenario-run").classList.remove("hidden");
    $("#scenario-run-label").textContent = `run ${run.id}: queued`;
    refreshRuns();
  } catch (e) { showValidation(e.detail && e.detail.error ? e.detail : null, null); if (!(e.detail && e.detail.error)) banner(e.message); }
});
$("#scenario-run-cancel").addEventListener("click", () => { if (S.watch) cancelRun(S.watch); });

// ====================================================================== runs
async function cancelRun(id) {
  try { await api("POST", `/api/runs/${id}/cancel`); } catch (e) { toast(e.message); }
  refreshRuns();
}
async function deleteRun(id) {
  try { await api("DELETE", `/api/runs/${id}`); } catch (e) { toast(e.message); }
  refreshRuns();
}
function renderRuns() {
  const tb = $("#runs-table tbody");
  tb.replaceChildren(...S.runs.map(r => el("tr", { "data-run": r.id },
    el("td", { text: r.id }),
    el("td", { text: r.label }),
    el("td", { class: `state-${r.state}`, text: r.state }),
    el("td", {}, el("progress", { max: 1, value: r.progress || 0 }), ` ${Math.round(100 * (r.progress || 0))} %`),
    el("td", { class: "num", text: r.wall_time_s ? r.wall_time_s.toFixed(1) : "" }),
    el("td", { class: r.state === "failed" ? "err" : "", text: r.error || (r.phase || "") }),
    el("td", {},
      r.state === "done" ? el("button", { text: "results", onclick: () => { showTab("results"); selectResults(r.id); } }) : null,
      (r.state === "queued" || r.state === "running") ? el("button", { text: "cancel", class: "cancel", onclick: () => cancelRun(r.id) }) : null,
      ["done", "failed", "cancelled"].includes(r.state) ? el("button", { text: "delete", onclick: () => deleteRun(r.id) }) : null),
  )));
  const active = S.runs.filter(r => r.state === "queued" || r.state === "running").length;
  $("#runs-badge").textContent = active ? String(active) : "";
}
async function refreshRuns() {
  try { S.runs = await api("GET", "/api/runs"); } catch (e) { return; }
  renderRuns();
  // runs finished since the last poll (also ones queued over the API) become choosable at once
  const doneIds = S.runs.filter(r => r.state === "done").map(r => r.id).join(",");
  if (doneIds !== S.doneIds) { S.doneIds = doneIds; fillRunSelects(); }
  if (S.watch) {
    const r = S.runs.find(x => x.id === S.watch);
    if (r) {
      $("#scenario-run-progress").value = r.progress || 0;
      $("#scenario-run-label").textContent = `run ${r.id}: ${r.state}${r.state === "running" ? ` t = ${(r.t_s || 0).toFixed(2)} s of ${r.t_end_s} s` : ""}`;
      $("#scenario-run-cancel").disabled = !(r.state === "queued" || r.state === "running");
      if (r.state === "done") { S.watch = null; showTab("results"); selectResults(r.id); }
      else if (r.state === "failed") { S.watch = null; banner(`run ${r.id} failed: ${r.error}`); }
      else if (r.state === "cancelled") { S.watch = null; toast(`run ${r.id} cancelled`); }
    }
  }
}
function pollLoop() {
  const active = S.runs.some(r => r.state === "queued" || r.state === "running") || S.watch;
  refreshRuns().finally(() => setTimeout(pollLoop, active ? 400 : 2000));
}

// ====================================================================== results
function fillRunSelects() {
  const done = S.runs.filter(r => r.state === "done");
  const lab = r => `${r.id} — ${r.label.slice(0, 60)}`;
  for (const id of ["#results-run", "#cmp-a", "#cmp-b"]) {
    const sel = $(id), cur = sel.value;
    sel.replaceChildren(...done.map(r => el("option", { value: r.id, text: lab(r) })));
    if (cur && done.some(r => r.id === cur)) sel.value = cur;
  }
  if (!$("#cmp-b").dataset.touched && done.length > 1) { $("#cmp-b").value = done[0].id; $("#cmp-a").value = done[1].id; }
  if (S.resultsRun) $("#results-run").value = S.resultsRun;
  else if (done.length && !$("#tab-results").classList.contains("hidden")) selectResults(done[0].id);
}
$("#results-run").addEventListener("change", (e) => selectResults(e.target.value));
$("#cmp-a").addEventListener("change", (e) => { $("#cmp-b").dataset.touched = "1"; });
$("#cmp-b").addEventListener("change", (e) => { $("#cmp-b").dataset.touched = "1"; });

async function selectResults(id) {
  S.resultsRun = id;
  fillRunSelects();
  $("#results-run").value = id;
  $("#results-empty").classList.add("hidden");
  $("#results-body").classList.remove("hidden");
  $("#results-body").dataset.run = "";
  const [res, ser] = await Promise.all([api("GET", `/api/runs/${id}/results`), api("GET", `/api/runs/${id}/series`)]);
  if (S.resultsRun !== id) return;
  renderDownloads(id);
  plotSpeeds(ser.speeds);
  plotEnergy(ser.energy);
  plotForces(ser.forces);
  const peak = [...res.summary.interfaces].sort((a, b) => b.peak_force_kN - a.peak_force_kN)[0];
  const sel = $("#fs-interface");
  sel.replaceChildren(...res.interfaces.map(n => el("option", { value: n, text: n })));
  if (peak) sel.value = peak.name;
  await plotForceStroke(id, sel.value);
  const w = $("#results-warnings");
  w.replaceChildren(...(res.warnings || []).map(x => el("p", { class: "warnings", text: "warning: " + x })));
  $("#results-tables").replaceChildren(...res.tables.map(renderTable));
  $("#results-body").dataset.run = id;  // the page is complete for this run
}
$("#fs-interface").addEventListener("change", (e) => plotForceStroke(S.resultsRun, e.target.value));

function renderDownloads(id) {
  const files = [["summary.json", "summary.json"], ["cars.csv", "cars.csv"], ["interfaces.csv", "interfaces.csv"], ["elements.csv", "elements.csv"], ["energy.csv", "energy.csv"], ["events.csv", "events.csv"], ["scenario.toml", "scenario.toml"], ["report.html", "report (HTML)"], ["report.pdf", "report (PDF)"]];
  $("#downloads").replaceChildren("Download: ", ...files.map(([f, label]) => el("a", { href: `/api/runs/${id}/files/${f}`, download: f.startsWith("report") ? null : `${id}_${f}`, target: f === "report.html" ? "_blank" : null, title: f.startsWith("report") ? "written on the first request (about 20 s for a large run)" : f, text: label })));
}
function trainDash(train, trains) { return Object.keys(trains).indexOf(train) % 2 ? "dot" : "solid"; }
function plotSpeeds(sp) {
  const trains = [...new Set(sp.series.map(s => s.train))];
  const traces = sp.series.map((s, i) => {
    const k = trains.indexOf(s.train);
    const inTrain = sp.series.filter(x => x.train === s.train).indexOf(s);
    const n = sp.series.filter(x => x.train === s.train).length;
    const shade = 35 + Math.round(40 * inTrain / Math.max(1, n - 1));
    return { x: sp.t, y: s.y, name: s.name, type: "scatter", mode: "lines", line: { width: 1.3, color: k % 2 ? `hsl(0,70%,${shade}%)` : `hsl(215,70%,${shade}%)` } };
  });
  Plotly.react("plot-speeds", traces, layout("time, s", "speed, km/h"), PLOT_CONFIG);
}
const ENERGY_LABELS = { kinetic_kJ: "kinetic", couplers_kJ: "couplers (absorbed)", car_bodies_kJ: "car bodies", friction_kJ: "brakes (friction)", stored_elastic_kJ: "stored elastically (in couplers)" };
function plotEnergy(en) {
  const traces = en.series.map((s, i) => ({ x: en.t, y: s.y, name: ENERGY_LABELS[s.name] || s.name, type: "scatter", mode: "lines", line: { color: PALETTE[i % 10], dash: s.name === "stored_elastic_kJ" ? "dot" : "solid" } }));
  const sum = en.t.map((_, j) => ["kinetic_kJ", "couplers_kJ", "car_bodies_kJ", "friction_kJ"].reduce((a, k) => { const s = en.series.find(x => x.name === k); return a + (s ? (s.y[j] || 0) : 0); }, 0));
  traces.push({ x: en.t, y: sum, name: "sum (initial energy)", type: "scatter", mode: "lines", line: { color: "#000", dash: "dash", width: 1 } });
  Plotly.react("plot-energy", traces, layout("time, s", "energy, kJ"), PLOT_CONFIG);
}
function plotForces(fo) {
  const traces = fo.series.map((s, i) => ({ x: fo.t, y: s.y, name: s.name, type: "scatter", mode: "lines", line: { width: 1, color: PALETTE[i % 10] } }));
  Plotly.react("plot-forces", traces, layout("time, s", "interface force, kN", { showlegend: fo.series.length <= 12 }), PLOT_CONFIG);
}
async function plotForceStroke(id, iface) {
  if (!iface) return;
  const fs = await api("GET", `/api/runs/${id}/force-stroke?interface=${encodeURIComponent(iface)}`);
  const traces = [{ x: fs.stroke_mm, y: fs.force_kN, name: `${iface}: interface stroke`, type: "scatter", mode: "lines", line: { color: "#000", width: 2.2 } }];
  fs.elements.forEach((e, i) => {
    const c = PALETTE[i % 10];
    traces.push({ x: e.x, y: e.y, name: `${e.name} (${e.kind})`, type: "scatter", mode: "lines", line: { color: c, width: 1.4 } });
    e.characteristic.forEach(cv => traces.push({ x: cv.x, y: cv.y, name: cv.label, type: "scatter", mode: "lines", line: { color: c, dash: "dash", width: 1 }, opacity: 0.7, legendgroup: e.name }));
  });
  Plotly.react("plot-force-stroke", traces, layout("stroke / deflection, mm", "force, kN"), PLOT_CONFIG);
}
function renderTable(t) {
  const num = (v) => typeof v === "number";
  return el("div", { class: "table-block", id: `table-${t.id}` },
    el("h3", { text: t.title }),
    el("table", { class: "data", "data-table": t.id },
      el("thead", {}, el("tr", {}, t.columns.map(c => el("th", { text: c })))),
      el("tbody", {}, t.cells.map((row, i) => el("tr", { class: t.flags[i] ? "flag" : null },
        row.map((c, j) => el("td", { class: num(t.rows[i][j]) ? "num" : null, "data-value": num(t.rows[i][j]) ? String(t.rows[i][j]) : null, text: c })))))),
    t.note ? el("p", { class: "note", text: t.note }) : null);
}

// ====================================================================== compare
$("#cmp-btn").addEventListener("click", async () => {
  const a = $("#cmp-a").value, b = $("#cmp-b").value;
  if (!a || !b) { toast("choose two finished runs"); return; }
  let c;
  try { c = await api("GET", `/api/compare?a=${a}&b=${b}`); } catch (e) { toast(e.message); return; }
  $("#cmp-body").classList.remove("hidden");
  const sp = [], en = [];
  c.overlays.forEach((o, k) => {
    const dash = k ? "dash" : "solid";
    o.speeds.series.forEach((s, i) => sp.push({ x: o.speeds.t, y: s.y, name: `${k ? "B" : "A"} ${s.name}`, legendgroup: k ? "B" : "A", type: "scatter", mode: "lines", line: { dash, width: 1, color: PALETTE[i % 10] } }));
    o.energy.series.forEach((s, i) => en.push({ x: o.energy.t, y: s.y, name: `${k ? "B" : "A"} ${ENERGY_LABELS[s.name] || s.name}`, type: "scatter", mode: "lines", line: { dash, color: PALETTE[i % 10] } }));
  });
  Plotly.react("plot-cmp-speeds", sp, layout("time, s", "speed, km/h", { showlegend: false }), PLOT_CONFIG);
  Plotly.react("plot-cmp-energy", en, layout("time, s", "energy, kJ"), PLOT_CONFIG);
  const f = (v, spec) => v === null || v === undefined ? "—" : (spec === "d" ? String(v) : (spec.endsWith("e") ? Number(v).toExponential(2) : Number(v).toFixed(Number((spec.match(/\.(\d)/) || [0, 1])[1]))));
  $("#cmp-table").replaceChildren(el("table", { class: "data", id: "cmp-figures" },
    el("thead", {}, el("tr", {}, el("th", { text: "figure" }), el("th", { text: `A: ${c.labels[0]}` }), el("th", { text: `B: ${c.labels[1]}` }), el("th", { text: "B − A" }), el("th", { text: "B − A, %" }))),
    el("tbody", {}, c.figures.map(r => el("tr", {}, el("td", { text: r.label }), ...r.values.map(v => el("td", { class: "num", text: f(v, r.format) })),
      el("td", { class: "num", text: f(r.difference, r.format) }), el("td", { class: "num", text: r.difference_percent === null ? "—" : r.difference_percent.toFixed(1) }))))));
});

// ====================================================================== library
async function loadLibrary(select) {
  const items = await api("GET", "/api/library");
  const list = $("#library-list");
  list.replaceChildren(...items.map(it => el("li", { "data-item": it.name, class: S.item && S.item.name === it.name ? "active" : null, onclick: () => openItem(it.name), title: it.description || "" },
    el("div", {}, it.name, el("span", { class: `src ${it.source}`, text: it.source + (it.shadows_reference ? " (replaces reference)" : "") })),
    el("div", { class: "kind", text: it.kind }))));
  if (select) openItem(select);
}
async function openItem(name) {
  let it;
  try { it = await api("GET", "/api/library/" + encodeURIComponent(name)); } catch (e) { toast(e.message); return; }
  S.item = it;
  S.itemEdit = { params: JSON.parse(JSON.stringify(it.params)), table: it.table ? JSON.parse(JSON.stringify(it.table)) : null, description: it.description };
  $$("#library-list li").forEach(li => li.classList.toggle("active", li.dataset.item === name));
  renderItem();
}
function renderItem() {
  const it = S.item, ed = S.itemEdit;
  const view = $("#item-view");
  const prov = it.provenance ? el("details", {}, el("summary", { text: "provenance" + (it.provenance.reconstructed ? " (reconstructed)" : "") }), el("pre", { class: "small", text: Object.entries(it.provenance).map(([k, v]) => `${k}: ${Array.isArray(v) ? v.join("\n  ") : v}`).join("\n") })) : null;
  const params = el("table", { class: "data params" }, el("tbody", {}, Object.entries(ed.params).map(([k, v]) => el("tr", {},
    el("th", { text: k }), el("td", {}, el("input", { value: typeof v === "object" ? JSON.stringify(v) : String(v), "data-param": k, oninput: onParamInput }), el("div", { class: "err" }))))));
  const saveName = it.source === "user" ? it.name : `${it.name}_edit`;
  view.replaceChildren(
    el("h2", {}, it.name, " ", el("span", { class: `src ${it.source}`, text: it.source })),
    el("p", { class: "muted", text: `${it.kind} — ${it.description || ""}` }),
    prov,
    it.plot && it.plot.members ? el("p", { class: "small", text: it.kind === "assembly" ? "members: " + it.plot.members.map(m => `${m.name} (${m.kind})`).join(" → ") : "" }) : null,
    it.plot && it.plot.mass_t !== undefined ? el("p", { text: `mass ${fmt(it.plot.mass_t, 4)} t, body end: ${it.plot.body_end || "none"}` }) : null,
    el("div", { class: "actions" },
      el("label", {}, "save as ", el("input", { id: "item-save-name", value: saveName, size: 28 })),
      el("button", { class: "primary", text: "Save to user library", onclick: saveItem, id: "item-save" }),
      it.source === "user" ? el("button", { text: "delete", onclick: deleteItem }) : null,
      el("span", { id: "item-status", class: "muted", text: it.source === "user" ? "" : "reference items are read-only; saving writes a copy into the user library" })),
    el("div", { id: "item-error", class: "error-banner hidden" }),
    el("div", { class: "item-grid" },
      el("div", { class: "item-plot-box" }, el("div", { id: "item-plot", class: "plot" })),
      el("div", {},
        Object.keys(ed.params).length ? el("h3", { text: "Parameters" }) : null, Object.keys(ed.params).length ? params : null,
        ed.table ? el("h3", { text: "Curve table" }) : null,
        ed.table ? el("label", { class: "file" }, "import curve table (CSV, units in the header) ", el("input", { type: "file", accept: ".csv,text/csv", id: "import-csv", onchange: importCsv })) : null,
        ed.table ? el("div", {}, el("table", { class: "data curve-table", id: "curve-table" }), el("button", { text: "add row", onclick: () => { ed.table.rows.push([...ed.table.rows[ed.table.rows.length - 1]]); renderCurveTable(); scheduleCheck(); } })) : null)),
  );
  if (ed.table) renderCurveTable();
  plotItem(it.plot);
}
function renderCurveTable() {
  const ed = S.itemEdit;
  const tb = $("#curve-table");
  tb.replaceChildren(
    el("thead", {}, el("tr", {}, el("th", { text: "#" }), ed.table.columns.map(c => el("th", { text: c })), el("th"))),
    el("tbody", {}, ed.table.rows.map((row, i) => el("tr", { "data-row": i },
      el("td", { text: i + 1 }),
      row.map((v, j) => el("td", {}, el("input", { value: String(v), "data-row": i, "data-col": j, oninput: onCellInput }))),
      el("td", {}, el("button", { text: "×", title: "delete row", onclick: () => { ed.table.rows.splice(i, 1); renderCurveTable(); scheduleCheck(); } }))))));
}
function onCellInput(ev) {
  const i = Number(ev.target.dataset.row), j = Number(ev.target.dataset.col);
  const v = ev.target.value.trim(), n = Number(v);
  S.itemEdit.table.rows[i][j] = v !== "" && Number.isFinite(n) ? n : v;
  scheduleCheck();
}
function onParamInput(ev) {
  const k = ev.target.dataset.param, v = ev.target.value.trim();
  let val = v;
  if (v !== "" && Number.isFinite(Number(v))) val = Number(v);
  else if (v === "true" || v === "false") val = v === "true";
  else { try { if (v.startsWith("[") || v.startsWith("{")) val = JSON.parse(v); } catch (e) { /* keep the text */ } }
  S.itemEdit.params[k] = val;
  scheduleCheck();
}
function scheduleCheck() {
  clearTimeout(S.checkTimer);
  S.checkTimer = setTimeout(checkItem, 250);
}
function itemBody() {
  const ed = S.itemEdit;
  const b = { kind: S.item.kind, params: ed.params, description: ed.description, base: S.item.name };
  if (ed.table) b.table = ed.table;
  return b;
}
function showItemError(err) {
  const box = $("#item-error");
  $$("#item-view .invalid").forEach(e => e.classList.remove("invalid"));
  $$("#item-view .bad").forEach(e => e.classList.remove("bad"));
  $$("#item-view .params .err").forEach(e => { e.textContent = ""; });
  $$("#item-row-error").forEach(e => e.remove());
  if (!err) { box.classList.add("hidden"); return; }
  box.textContent = err.message;
  box.classList.remove("hidden");
  if (err.table_row !== undefined && err.table_row !== null) {
    const tr = $(`#curve-table tr[data-row="${err.table_row}"]`);
    if (tr) {
      tr.classList.add("bad");
      const cell = err.table_column !== null && err.table_column !== undefined ? $(`input[data-row="${err.table_row}"][data-col="${err.table_column}"]`) : null;
      if (cell) cell.classList.add("invalid");
      // the message right below the row it concerns
      tr.after(el("tr", { id: "item-row-error" }, el("td", { colspan: tr.cells.length, class: "err", text: shortError(err) + (err.row ? ` (row ${err.row})` : "") })));
    }
  } else if (err.key) {
    const inp = $$("#item-view [data-param]").find(i => err.key === i.dataset.param || err.key.startsWith(i.dataset.param));
    if (inp) { inp.classList.add("invalid"); inp.parentElement.querySelector(".err").textContent = shortError(err); }
  }
}
async function checkItem() {
  try {
    const r = await api("POST", `/api/library/${encodeURIComponent(S.item.name)}/check`, itemBody());
    showItemError(null);
    $("#item-status").textContent = "valid (not saved)";
    plotItem(r.plot);
  } catch (e) {
    showItemError(e.detail && e.detail.error ? e.detail.error : { message: e.message });
    $("#item-status").textContent = "invalid";
    plotRawTable();
  }
}
function plotItem(plot) {
  if (!plot) return;
  const traces = plot.curves.map((c, i) => ({ x: c.x, y: c.y, name: c.label, type: "scatter", mode: "lines+markers", marker: { size: 4 }, line: { color: PALETTE[i % 10], dash: c.dash ? "dot" : "solid" } }));
  Plotly.react("item-plot", traces, layout(plot.x_label, plot.y_label, { legend: { orientation: "h", y: -0.2, font: { size: 10 } }, margin: { l: 60, r: 10, t: 10, b: 20 } }), PLOT_CONFIG);
}
function plotRawTable() {
  const t = S.itemEdit.table;
  if (!t) return;
  const x = t.rows.map(r => r[0]);
  const traces = t.columns.slice(1).map((c, j) => ({ x, y: t.rows.map(r => r[j + 1]), name: `${c} (as entered, invalid)`, type: "scatter", mode: "lines+markers", line: { color: PALETTE[(j + 3) % 10] } }));
  Plotly.react("item-plot", traces, layout(t.columns[0], "value", { legend: { orientation: "h", y: -0.2, font: { size: 10 } }, margin: { l: 60, r: 10, t: 10, b: 20 } }), PLOT_CONFIG);
}
async function saveItem() {
  const name = $("#item-save-name").value.trim();
  try {
    if (!(await saveAsking("/api/library/" + encodeURIComponent(name), itemBody(), `The user-library item '${name}'`))) return;
    toast(`saved '${name}' into the user library`);
    await loadOptions();
    await loadLibrary(name);
  } catch (e) {
    showItemError(e.detail && e.detail.error ? e.detail.error : { message: e.message });
  }
}
async function deleteItem() {
  try { await api("DELETE", "/api/library/" + encodeURIComponent(S.item.name)); } catch (e) { toast(e.message); return; }
  S.item = null;
  $("#item-view").replaceChildren(el("p", { class: "muted", text: "deleted" }));
  await loadOptions();
  loadLibrary();
}
async function importCsv(ev) {
  const f = ev.target.files[0];
  if (!f) return;
  const fd = new FormData();
  fd.append("file", f);
  try {
    const r = await api("POST", `/api/library/${encodeURIComponent(S.item.name)}/import-csv`, undefined, { form: fd });
    S.itemEdit.table = r.table;
    renderCurveTable();
    plotItem(r.plot);
    showItemError(null);
    $("#item-status").textContent = `imported ${f.name} (not saved)`;
  } catch (e) { showItemError(e.detail && e.detail.error ? e.detail.error : { message: e.message }); }
}
$("#fit-btn").addEventListener("click", async () => {
  const files = $("#fit-files").files;
  if (!files.length) { toast("choose rig record CSV files"); return; }
  const fd = new FormData();
  fd.append("kind", $("#fit-kind").value);
  fd.append("name", $("#fit-name").value.trim());
  for (const f of files) fd.append("files", f);
  $("#fit-report").textContent = "fitting …";
  try {
    const r = await api("POST", "/api/library/fit", undefined, { form: fd });
    $("#fit-report").textContent = r.fit_report || "fitted";
    await loadOptions();
    await loadLibrary(r.name);
  } catch (e) { $("#fit-report").textContent = e.message; }
});

// ====================================================================== start
(async function start() {
  try {
    const info = await api("GET", "/api/info");
    $("#version").textContent = `v${info.version} — workspace ${info.workspace}`;
    await loadOptions();
    await loadExamples();
    await loadLibrary();
    await refreshRuns();
    const done = S.runs.filter(r => r.state === "done");
    if (done.length) $("#results-empty").textContent = "Choose a run above.";
  } catch (e) { banner("the server did not answer: " + e.message); }
  pollLoop();
  document.body.dataset.ready = "1";
})();
