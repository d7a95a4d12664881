// The ride-comfort page (ride.html): pick a shipped ride example or paste/upload a
// mountopt.ride/1 scenario, run it through POST /api/ride, and show its cases side by side:
// the weighted-r.m.s. table, PSDs and time histories (full vehicle), or the first-mode table
// and the displacement-against-frequency curves (quarter car). The API is SI; the page shows
// m/s², rad/s², mm, N/mm, Hz, km/h and rpm.
import { getJSON } from "./api.js";
import { $, el, params, plotly, selectInTextarea, setStatus, PLOT_CONFIG, baseLayout } from "./dom.js";
import { drawPlot } from "./charts/plot.js";
import { fmt } from "./units.js";

const FORMAT = "mountopt.ride/1";
const COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"];
const color = (i) => COLORS[i % COLORS.length];
const DASHES = ["solid", "dash", "dot"];
const dash = (i) => DASHES[Math.floor(i / COLORS.length) % DASHES.length];
const lineStyle = (i, width) => ({ color: color(i), width, dash: dash(i) });
const swatch = (i) => el("span", { class: `swatch ${dash(i)}`, style: `--c:${color(i)}`, "aria-hidden": "true" });
const signed = (v, d) => (v === null || v === undefined || !Number.isFinite(v) ? "–" : `${v < 0 ? "−" : ""}${Math.abs(v).toFixed(d)}`);

const state = { result: null, scenario: null, visible: [] };

// ------------------------------------------------------------------ units and labels

const sup2 = (u) => String(u || "").replace(/\^2/g, "²").replace(/\^3/g, "³");

const RMS_ROWS = [
  { key: "awb", sym: ["a", "wb"], what: "vertical, weighted", weighting: "Wk", unit: "m/s^2" },
  { key: "awphi", sym: ["a", "wφ"], what: "pitch, weighted", weighting: "We", unit: "rad/s^2" },
  { key: "awteta", sym: ["a", "wθ"], what: "roll, weighted", weighting: "We", unit: "rad/s^2" },
  { key: "ab", sym: ["a", "b"], what: "vertical, unweighted", weighting: "–", unit: "m/s^2" },
  { key: "aphi", sym: ["a", "φ"], what: "pitch, unweighted", weighting: "–", unit: "rad/s^2" },
  { key: "ateta", sym: ["a", "θ"], what: "roll, unweighted", weighting: "–", unit: "rad/s^2" },
];

const PSD_SIGNALS = {
  z: { label: "body vertical acceleration", unit: "(m/s²)²/Hz" },
  pitch: { label: "body pitch acceleration", unit: "(rad/s²)²/Hz" },
  roll: { label: "body roll acceleration", unit: "(rad/s²)²/Hz" },
};

const TIME_SIGNALS = {
  body_z_acc: { label: "Body vertical acceleration", unit: "m/s²", scale: 1 },
  body_pitch_acc: { label: "Body pitch acceleration", unit: "rad/s²", scale: 1 },
  body_roll_acc: { label: "Body roll acceleration", unit: "rad/s²", scale: 1 },
  engine_z: { label: "Engine bounce displacement", unit: "mm", scale: 1e3 },
  road_FL: { label: "Road profile, front left", unit: "mm", scale: 1e3 },
};

const num = (v, digits = 4) => (v === null || v === undefined ? "–" : fmt(v, digits));
const fixedOr = (v, d) => (v === null || v === undefined || !Number.isFinite(v) ? "–" : v.toFixed(d));

// ------------------------------------------------------------------ errors

// 422 bodies of /api/ride: {detail: [{path, msg}], errors: ["path: reason"]} (older: detail[].loc).
export function errorItems(status, body) {
  if (body && Array.isArray(body.errors) && body.errors.length) {
    return body.errors.map((e) => {
      const at = String(e).indexOf(": ");
      return at > 0 ? { path: e.slice(0, at), msg: e.slice(at + 2) } : { path: "(top level)", msg: String(e) };
    });
  }
  if (body && Array.isArray(body.detail)) {
    return body.detail.map((d) => {
      const loc = (d.loc || []).filter((p, i) => !(i === 0 && p === "body"));
      const path = loc.reduce((acc, p) => (typeof p === "number" ? `${acc}[${p}]` : acc ? `${acc}.${p}` : String(p)), "");
      return { path: d.path || path || "(top level)", msg: d.msg ?? String(d) };
    });
  }
  if (body && typeof body.detail === "string") return [{ path: "(top level)", msg: body.detail }];
  return [{ path: "(top level)", msg: `HTTP ${status}` }];
}

// Put the caret on the field an error names in the editor (best effort): walk the path's
// keys in order, skipping to the n-th occurrence of the next key for a list index [n].
function selectField(path) {
  const textarea = $("#scenario-json");
  const text = textarea.value;
  const parts = [];
  for (const part of path.split(".")) {
    const m = /^([^[]*)((?:\[\d+\])*)$/.exec(part);
    if (!m) continue;
    const idx = [...m[2].matchAll(/\[(\d+)\]/g)].map((x) => Number(x[1]));
    if (m[1] && !m[1].startsWith("(")) parts.push({ key: m[1], skip: 0 });
    if (idx.length && parts.length) parts[parts.length - 1].after = idx[idx.length - 1];
  }
  let from = 0, at = -1, skip = 0;
  for (const { key, after } of parts) {
    let found = text.indexOf(`"${key}"`, from);
    for (let n = 0; n < skip && found >= 0; n++) found = text.indexOf(`"${key}"`, found + 1);
    if (found < 0) break;
    at = found;
    from = found + key.length + 2;
    skip = after || 0;
  }
  const last = parts[parts.length - 1]?.key;
  if (last && (at < 0 || text.slice(at + 1, at + 1 + last.length) !== last)) {
    const again = text.indexOf(`"${last}"`);
    if (again >= 0) at = again;
  }
  if (at < 0) { textarea.focus(); return; }
  const end = text.indexOf('"', at + 1) + 1;
  selectInTextarea(textarea, at, end > at ? end : at + 1);
}

function showErrors(items) {
  const list = $("#run-errors");
  list.replaceChildren(...items.map((i) => el("li", { dataset: { path: i.path } },
    el("button", { type: "button", class: "link", title: "show this field in the JSON", onclick: () => selectField(i.path) },
      el("code", {}, i.path)), ": ", i.msg)));
  $("#scenario-json").setAttribute("aria-invalid", items.length ? "true" : "false");
}

// ------------------------------------------------------------------ scenario input

async function loadExamples() {
  const select = $("#example");
  try {
    const { examples } = await getJSON("/api/ride/examples");
    select.replaceChildren(...examples.map((e) => el("option", { value: e.file },
      `${e.file} — ${e.model === "quarter_car" ? "quarter car" : "full vehicle"}, ${e.cases} case${e.cases === 1 ? "" : "s"}`)));
    if (!examples.length) select.replaceChildren(el("option", { value: "" }, "(no shipped ride examples)"));
  } catch (e) {
    select.replaceChildren(el("option", { value: "" }, "(examples unavailable)"));
  }
}

async function loadExample(file) {
  const status = $("#run-status");
  try {
    const doc = await getJSON(`/api/examples/${encodeURIComponent(file)}`);
    $("#scenario-json").value = JSON.stringify(doc, null, 2);
    showErrors([]);
    setStatus(status, `Loaded ${file}. Run it, or edit it first.`);
    return true;
  } catch (e) {
    setStatus(status, `Could not load ${file}: ${e.message}`, "errors");
    return false;
  }
}

// The document to post: the editor's JSON with the two output switches applied.
function requestBody(text) {
  let doc;
  try {
    doc = JSON.parse(text);
  } catch (e) {
    return { errors: [{ path: "(top level)", msg: `invalid JSON: ${e.message}` }] };
  }
  if (!doc || typeof doc !== "object" || Array.isArray(doc)) return { errors: [{ path: "(top level)", msg: "must be a JSON object" }] };
  if (doc.model !== "quarter_car" && doc.format === FORMAT) {
    doc.outputs = { ...(doc.outputs && typeof doc.outputs === "object" ? doc.outputs : {}) };
    if ($("#want-psd").checked) doc.outputs.psd = true;
    if ($("#want-time").checked) doc.outputs.time_histories = true;
  }
  return { doc, errors: [] };
}

async function run() {
  const status = $("#run-status");
  const button = $("#run");
  const { doc, errors } = requestBody($("#scenario-json").value);
  if (errors.length) {
    showErrors(errors);
    setStatus(status, "Not run: fix the JSON first.", "errors");
    $("#results").hidden = true;
    document.body.dataset.state = "error";
    return;
  }
  button.disabled = true;
  document.body.dataset.state = "running";
  const t0 = performance.now();
  setStatus(status, "Running…");
  const tick = setInterval(() => setStatus(status, `Running… ${Math.round((performance.now() - t0) / 1000)} s`), 1000);
  try {
    const response = await fetch("/api/ride", {
      method: "POST", headers: { "content-type": "application/json", accept: "application/json" }, body: JSON.stringify(doc),
    });
    const text = await response.text();
    let body = null;
    try { body = text ? JSON.parse(text) : null; } catch { body = { detail: text }; }
    if (!response.ok) {
      const items = errorItems(response.status, body);
      showErrors(items);
      setStatus(status, `Not run: the server found ${items.length} problem(s) (HTTP ${response.status}).`, "errors");
      $("#results").hidden = true;
      document.body.dataset.state = "error";
      return;
    }
    showErrors([]);
    const seconds = (performance.now() - t0) / 1000;
    setStatus(status, `Ran ${body.cases.length} case(s) in ${seconds.toFixed(1)} s.`, "ok-msg");
    render(body, doc);
    document.body.dataset.state = "done";
    $("#results-title").focus({ preventScroll: true });
    $("#results").scrollIntoView({ block: "start" });
  } catch (e) {
    showErrors([{ path: "(top level)", msg: e.message }]);
    setStatus(status, "Not run: the request failed.", "errors");
    $("#results").hidden = true;
    document.body.dataset.state = "error";
  } finally {
    clearInterval(tick);
    button.disabled = false;
  }
}

// ------------------------------------------------------------------ results

function caseHeader(name, i) {
  return el("th", { class: "case", scope: "col", dataset: { case: String(i) } },
    swatch(i), name);
}

function sectionRow(text, n) {
  return el("tr", { class: "section" }, el("th", { colspan: String(n), scope: "colgroup" }, text));
}

function deltaSpan(v, v0) {
  if (v === null || v0 === null || v === undefined || v0 === undefined || !v0) return null;
  const d = (100 * (v - v0)) / Math.abs(v0);
  return el("span", { class: `delta ${d < -0.05 ? "better" : d > 0.05 ? "worse" : ""}` },
    `${d > 0 ? "+" : d < 0 ? "−" : "±"}${Math.abs(d).toFixed(1)} %`);
}

// The case a column's percentage compares with (the "Percentages against" menu), or null.
function refCase(cases, i) {
  const mode = $("#delta-ref").value;
  if (mode === "first") return i > 0 ? cases[0] : null;
  if (mode === "left") return i > 0 ? cases[i - 1] : null;
  return null;
}

function rmsTable(result) {
  const cases = result.cases;
  const n = 3 + cases.length;
  const head = el("thead", {}, el("tr", {}, el("th", { class: "text", scope: "col" }, "Measure"),
    el("th", { class: "text", scope: "col" }, "Weighting"), el("th", { class: "text", scope: "col" }, "Unit"),
    ...cases.map((c, i) => caseHeader(c.name, i))));
  const body = el("tbody");
  const valueRow = (r, weighted) => el("tr", { dataset: { measure: r.key } },
    el("td", { class: "measure" }, el("span", { class: "sym" }, r.sym[0], el("sub", {}, r.sym[1])), ` ${r.what}`),
    el("td", { class: "text" }, weighted ? (cases[0].weightings?.[r.key] || r.weighting).replace(/^W(\w)$/, "W$1") : "–"),
    el("td", { class: "text" }, sup2(cases[0].units?.[r.key] || r.unit)),
    ...cases.map((c, i) => {
      const v = c.rms?.[r.key];
      return el("td", { class: "value", dataset: { case: String(i), measure: r.key, value: v === null || v === undefined ? "" : String(v) } },
        num(v), deltaSpan(v, refCase(cases, i)?.rms?.[r.key]));
    }));
  body.append(sectionRow("Weighted r.m.s. (ISO 2631-1)", n), ...RMS_ROWS.slice(0, 3).map((r) => valueRow(r, true)));
  body.append(sectionRow("Unweighted r.m.s.", n), ...RMS_ROWS.slice(3).map((r) => valueRow(r, false)));
  const op = [
    ["Engine speed", "rpm", (c) => fixedOr(c.rpm, 0)],
    ["Vehicle speed", "km/h", (c) => fixedOr(c.speed_kmh, 1)],
    ["Engine excitation frequency", "Hz", (c) => fixedOr(c.engine_order2_hz, 1)],
    ["Mean engine torque", "N·m", (c) => fixedOr(c.mean_torque_Nm, 1)],
    ["Hydraulic-mount path", "", (c) => (c.hydraulic_mode ? c.hydraulic_mode.replace("_", " ") : "– (rubber)")],
    ["Lowest natural frequencies", "Hz", (c) => (c.natural_frequencies_hz || []).slice(0, 3).map((f) => f.toFixed(2)).join(", ") || "–"],
  ];
  body.append(sectionRow("Operating point", n), ...op.map(([label, unit, f]) => el("tr", {},
    el("td", { class: "measure" }, label), el("td", { class: "text" }, ""), el("td", { class: "text" }, unit),
    ...cases.map((c) => el("td", {}, f(c))))));
  return [head, body];
}

function qcTable(result) {
  const cases = result.cases;
  const n = 2 + cases.length;
  const head = el("thead", {}, el("tr", {}, el("th", { class: "text", scope: "col" }, "Measure"),
    el("th", { class: "text", scope: "col" }, "Unit"), ...cases.map((c, i) => caseHeader(c.name, i))));
  const body = el("tbody");
  (result.amplitudes_m || []).forEach((a, j) => {
    body.append(sectionRow(`α = ${fmt(a * 1e3, 3)} mm`, n));
    const fm = (c) => c.by_amplitude?.[j]?.first_mode || null;
    body.append(
      el("tr", {}, el("td", { class: "measure" }, "First-mode frequency"), el("td", { class: "text" }, "Hz (rad/s)"),
        ...cases.map((c) => {
          const w = fm(c)?.omega_rad_s;
          return el("td", { dataset: { value: w ?? "" } }, w === undefined || w === null ? "–" : `${(w / (2 * Math.PI)).toFixed(2)} (${fmt(w, 3)})`);
        })),
      el("tr", {}, el("td", { class: "measure" }, "x", el("sub", {}, "s,max"), " at the first mode"), el("td", { class: "text" }, "mm"),
        ...cases.map((c, i) => {
          const x = fm(c)?.x_s_max_m;
          return el("td", { class: "value", dataset: { case: String(i), amplitude: String(a), value: x ?? "" } }, x === undefined || x === null ? "–" : fmt(x * 1e3, 4));
        })),
      el("tr", {}, el("td", { class: "measure" }, "Reduction against the first case"), el("td", { class: "text" }, "%"),
        ...cases.map((c, i) => {
          const r = c.by_amplitude?.[j]?.first_mode_reduction_pct;
          return el("td", {}, i === 0 ? "(reference)" : signed(r, 1));
        })));
  });
  return [head, body];
}

function caseToggles(cases) {
  state.visible = cases.map(() => true);
  $("#case-list").replaceChildren(...cases.map((c, i) => el("label", { class: "inline", for: `show-case-${i}` },
    el("input", { type: "checkbox", id: `show-case-${i}`, checked: true, dataset: { case: String(i) },
      onchange: (ev) => { state.visible[i] = ev.target.checked; drawCharts(); } }),
    swatch(i), c.name)));
}

function render(result, scenario) {
  state.result = result;
  state.scenario = scenario;
  const quarter = result.model === "quarter_car";
  $("#results").hidden = false;
  $("#full-vehicle").hidden = quarter;
  $("#quarter-car").hidden = !quarter;
  $("#results-title").textContent = `Results: ${result.name || "(unnamed scenario)"}`;
  $("#results-line").textContent = `${quarter ? "Quarter car with engine (seed 000)" : "10-DOF full vehicle"} · ${result.cases.length} case(s)`;
  caseToggles(result.cases);
  if (quarter) {
    $("#qc-table").replaceChildren(...qcTable(result));
    $("#qc-amplitude").replaceChildren(...(result.amplitudes_m || []).map((a, j) => el("option", { value: String(j) }, `${fmt(a * 1e3, 3)} mm`)));
  } else {
    $("#rms-table").replaceChildren(...rmsTable(result));
  }
  drawCharts();
  window.__rideResult = result;
  document.body.dataset.ready = "1";
}

// ------------------------------------------------------------------ charts

function message(node, text) {
  plotly().purge(node);
  node.replaceChildren(el("p", { class: "hint", dataset: { message: "1" } }, text));
}

// Only the "No PSDs…" message may go: emptying the node would also remove Plotly's own
// DOM, and Plotly.react on a node it has drawn before only updates, so it drew nothing.
function clearMessage(node) {
  node.querySelector(":scope > p[data-message]")?.remove();
}

const PSD_DECADES = 10;

function drawPsd() {
  const node = $("#psd");
  const key = $("#psd-signal").value;
  const sig = PSD_SIGNALS[key];
  const cases = state.result.cases;
  if (!cases.some((c) => c.psd)) {
    message(node, "No PSDs in this result: tick “PSDs” and run again.");
    $("#psd-note").textContent = "";
    return;
  }
  clearMessage(node);
  const traces = cases.map((c, i) => {
    const f = c.psd?.f_hz || [];
    const p = c.psd?.[key] || [];
    const keep = f.map((x, k) => x > 0 && p[k] > 0);
    return {
      type: "scatter", mode: "lines", name: c.name, line: lineStyle(i, 1.5), visible: state.visible[i],
      x: f.filter((_, k) => keep[k]), y: p.filter((_, k) => keep[k]),
      hovertemplate: `%{x:.2f} Hz<br>%{y:.3e} ${sig.unit}<extra>${c.name}</extra>`,
    };
  });
  const f0 = cases.find((c) => c.psd)?.psd.f_hz || [];
  const df = f0.length > 2 ? f0[2] - f0[1] : null;
  $("#psd-note").textContent = `Welch estimate (Hann window, 50 % overlap${df ? `, Δf = ${fmt(df, 3)} Hz` : ""}) of the unweighted ${sig.label}, one-sided, up to ${fmt(f0[f0.length - 1], 3)} Hz; log-log.`;
  // ten decades under the highest value: below, a case's PSD is the integrator's round-off
  // (1e-36 where a case is excited above the plotted band), which autoscaling would show
  const top = Math.max(...traces.filter((t) => t.visible !== false && t.visible !== "legendonly").flatMap((t) => t.y));
  const range = Number.isFinite(top) && top > 0 ? [Math.log10(top) - PSD_DECADES, Math.log10(top) + 0.3] : undefined;
  drawPlot(node, traces, baseLayout({
    margin: { l: 70, r: 20, t: 40, b: 50 }, hovermode: "x unified",
    xaxis: { type: "log", title: { text: "Frequency [Hz]" }, exponentformat: "none" },
    // the signal is named in the menu above: a long title was cut at the chart's edge
    yaxis: { type: "log", title: { text: `PSD [${sig.unit}]` }, exponentformat: "power", range },
  }), PLOT_CONFIG);
}

function drawTime() {
  const node = $("#time");
  const key = $("#time-signal").value;
  const sig = TIME_SIGNALS[key];
  const cases = state.result.cases;
  if (!cases.some((c) => c.time)) {
    message(node, "No time histories in this result: tick “Time histories” and run again.");
    $("#time-note").textContent = "";
    return;
  }
  clearMessage(node);
  const traces = cases.map((c, i) => ({
    type: "scatter", mode: "lines", name: c.name, line: lineStyle(i, 1), visible: state.visible[i],
    x: c.time?.t || [], y: (c.time?.[key] || []).map((v) => (v === null ? null : v * sig.scale)),
    hovertemplate: `%{x:.3f} s<br>%{y:.4g} ${sig.unit}<extra>${c.name}</extra>`,
  }));
  const t = cases.find((c) => c.time)?.time.t || [];
  const dt = t.length > 1 ? t[1] - t[0] : null;
  const fs = Number(state.scenario?.simulation?.fs) || 1000;
  const step = dt ? Math.max(1, Math.round(dt * fs)) : 1;
  $("#time-note").textContent = dt
    ? (step > 1
      ? `One sample in ${step} of the ${fmt(fs, 4)} Hz record (Δt = ${fmt(dt * 1e3, 3)} ms), not low-pass filtered: content above ${fmt(1 / (2 * dt), 3)} Hz appears aliased. The r.m.s. values use the full record.`
      : `Every sample of the ${fmt(fs, 4)} Hz record (Δt = ${fmt(dt * 1e3, 3)} ms).`)
    + " Time from the end of the warm-up."
    : "";
  drawPlot(node, traces, baseLayout({
    margin: { l: 70, r: 20, t: 40, b: 50 },
    xaxis: { title: { text: "Time [s]" } },
    yaxis: { title: { text: `${sig.label} [${sig.unit}]` }, zeroline: true },
  }), PLOT_CONFIG);
}

function drawQuarterCar() {
  const r = state.result;
  const j = Number($("#qc-amplitude").value || 0);
  const omega = r.omega_rad_s || [];
  const hz = omega.map((w) => w / (2 * Math.PI));
  const disp = r.cases.map((c, i) => ({
    type: "scatter", mode: "lines", name: c.name, line: lineStyle(i, 1.5), visible: state.visible[i],
    x: hz, y: (c.by_amplitude?.[j]?.x_s_max_m || []).map((v) => (v === null ? null : v * 1e3)), customdata: omega,
    hovertemplate: `%{x:.2f} Hz (%{customdata:.1f} rad/s)<br>%{y:.4g} mm<extra>${c.name}</extra>`,
  }));
  const a = r.amplitudes_m?.[j];
  drawPlot($("#qc-displacement"), disp, baseLayout({
    margin: { l: 70, r: 20, t: 40, b: 50 },
    xaxis: { title: { text: "Engine excitation frequency [Hz]" } },
    // short: a long title is clipped at this chart's height (the card's heading names it)
    yaxis: { title: { text: `x<sub>s,max</sub> [mm]${a !== undefined ? `, α = ${fmt(a * 1e3, 3)} mm` : ""}` }, rangemode: "tozero" },
  }), PLOT_CONFIG);
  const prop = $("#qc-mount-prop").value;
  const mount = r.cases.map((c, i) => ({
    type: "scatter", mode: "lines", name: c.name, line: lineStyle(i, 1.5), visible: state.visible[i],
    x: hz, customdata: omega,
    y: prop === "k" ? (c.k_m_n_per_m || []).map((v) => (v === null ? null : v * 1e-3)) : c.b_m_ns_per_m || [],
    hovertemplate: `%{x:.2f} Hz (%{customdata:.1f} rad/s)<br>%{y:.4g} ${prop === "k" ? "N/mm" : "N·s/m"}<extra>${c.name}</extra>`,
  }));
  drawPlot($("#qc-mount"), mount, baseLayout({
    margin: { l: 70, r: 20, t: 40, b: 50 },
    xaxis: { title: { text: "Frequency [Hz]" } },
    yaxis: { title: { text: prop === "k" ? "Dynamic stiffness K(ω) [N/mm]" : "Damping C(ω) [N·s/m]" } },
  }), PLOT_CONFIG);
}

function drawCharts() {
  if (!state.result) return;
  if (state.result.model === "quarter_car") drawQuarterCar();
  else { drawPsd(); drawTime(); }
}

// ------------------------------------------------------------------ wiring

async function main() {
  const form = $("#ride-form");
  const textarea = $("#scenario-json");
  const examplesLoaded = loadExamples();
  $("#load-example").addEventListener("click", () => { const f = $("#example").value; if (f) loadExample(f); });
  $("#upload").addEventListener("change", async (ev) => {
    const file = ev.target.files?.[0];
    if (!file) return;
    textarea.value = await file.text();
    showErrors([]);
    setStatus($("#run-status"), `Read ${file.name} (${file.size} bytes).`);
  });
  form.addEventListener("submit", (ev) => { ev.preventDefault(); if (!$("#run").disabled) run(); });
  textarea.addEventListener("keydown", (ev) => {
    if (ev.key === "Enter" && (ev.ctrlKey || ev.metaKey)) { ev.preventDefault(); form.requestSubmit(); }
  });
  $("#delta-ref").addEventListener("change", () => {
    if (state.result && state.result.model !== "quarter_car") $("#rms-table").replaceChildren(...rmsTable(state.result));
  });
  for (const id of ["#psd-signal", "#time-signal", "#qc-amplitude", "#qc-mount-prop"]) $(id).addEventListener("change", drawCharts);
  await examplesLoaded;
  const wanted = params().get("example");
  if (wanted) {
    $("#example").value = wanted;
    if (await loadExample(wanted)) await run();
  }
  document.body.dataset.loaded = "1";
}

main().catch((e) => {
  setStatus($("#run-status"), `The page failed to start: ${e.message}`, "errors");
  console.warn(e);
});
