// Model-gap page: submit a measurement to POST /api/gap, poll the run, show the report; list
// the stored runs (GET /api/gap), and show one again with gap.html?run=ID.
// An ES module: HTTP through js/api.js (and so with js/token.js's token); the overlays in
// Plotly (js/gap/overlay.js).
import { ApiError, deleteJSON, getJSON, postJSON } from "./js/api.js";
import { channelOption, clearOverlay, drawOverlay } from "./js/gap/overlay.js";
import { gapParameterInfo, gapValue } from "./js/units.js";

const $ = (id) => document.getElementById(id);

function el(tag, attrs, text) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  if (text !== undefined) e.textContent = text;
  return e;
}
const fmt = (x, d = 4) => (x === null || x === undefined || !isFinite(x)) ? "–" : Number(x).toPrecision(d);

const RETRY_MS = [1000, 2000, 4000, 8000, 15000];  // a failed poll waits this long, then the last again
const sleep = (ms) => new Promise((res) => setTimeout(res, ms));
const runUrl = (id) => `/api/gap/${encodeURIComponent(id)}`;
const named = () => new URLSearchParams(window.location.search).get("run");

function setStatus(text, kind = "") {
  $("status").textContent = text;
  $("status").className = `status-line ${kind}`;
}
function showErrors(lines) {
  const ul = $("gap-errors");
  ul.textContent = "";
  for (const line of lines || []) ul.appendChild(el("li", {}, line));
}
// The server's own lines for a refused request ("path: reason"), if it gave any.
function errorLines(e) {
  if (Array.isArray(e.body?.errors) && e.body.errors.length) return e.body.errors;
  return (e.items || []).filter((i) => i.path !== "(top level)").map(ApiError.text);
}

async function loadExamples() {
  try {
    const body = await getJSON("/api/gap/examples");
    for (const name of body.examples || []) $("example").appendChild(el("option", { value: name }, name));
  } catch (e) { /* the page still works with pasted files */ }
}

$("file").addEventListener("change", async (ev) => {
  const f = ev.target.files[0];
  if (f) { $("measurement").value = await f.text(); $("example").value = ""; }
});

// A picked example shows its file in the editor; sent unchanged it runs as the example,
// edited it runs as the edited text.
let exampleText = "";
$("example").addEventListener("change", async () => {
  const name = $("example").value;
  $("measurement").value = exampleText = "";
  if (!name) return;
  try {
    const text = JSON.stringify(await getJSON(`/api/examples/measurement-${name}.json`), null, 1);
    if ($("example").value === name) $("measurement").value = exampleText = text;
  } catch (e) { /* the example still runs by its name */ }
});

function requestBody() {
  const example = $("example").value, text = $("measurement").value;
  if (example && (!text.trim() || text === exampleText)) return JSON.stringify({ example });
  return text.trim() ? text : null;
}

// One submission at a time: the button stays disabled until the server has answered
// (a double click would otherwise start two runs).
async function submit() {
  const button = $("run");
  if (button.disabled) return;
  showErrors([]);
  const body = requestBody();
  if (!body) { setStatus("Not run: paste a measurement, upload one or pick an example.", "errors"); return; }
  button.disabled = true;
  setStatus("submitting…");
  let answer;
  try {
    answer = await postJSON("/api/gap", body);
  } catch (e) {
    const lines = errorLines(e);
    setStatus(lines.length ? `Not run: the server found ${lines.length} problem${lines.length === 1 ? "" : "s"} (HTTP ${e.status}).`
      : `Not run: ${e.message}.`, "errors");
    showErrors(lines);
    return;
  } finally {
    button.disabled = false;
  }
  follow(answer.id);
}
$("run").addEventListener("click", submit);

let current = 0;  // the newest poll; an older one stops (another run was asked for)

function follow(id) {
  poll(id).catch((e) => { setStatus(`run ${id}: ${e.message}`, "errors"); console.warn(e); });
}

async function poll(id) {
  const mine = ++current;
  const started = Date.now();
  if (named() !== id) hideResult();  // the result on screen is another run's
  // the address names the run: a reload (or a link sent to a colleague) shows it again
  window.history.replaceState(null, "", `?run=${encodeURIComponent(id)}`);
  let failures = 0;
  for (;;) {
    let job;
    try {
      job = await getJSON(runUrl(id));
    } catch (e) {
      if (mine !== current) return;
      if (!(e instanceof ApiError) || !e.transient) { setStatus(`run ${id}: ${e.message}`, "errors"); showErrors(errorLines(e)); return; }
      // the run goes on on the server: ask again, less often the longer it fails
      const wait = RETRY_MS[Math.min(failures++, RETRY_MS.length - 1)];
      setStatus(`run ${id}: ${e.message}; trying again in ${wait / 1000} s`, "errors");
      await sleep(wait);
      if (mine !== current) return;
      continue;
    }
    if (mine !== current) return;
    failures = 0;
    // the progress line says the step while it runs; at the end it would repeat the status
    const step = job.progress && job.progress !== job.status ? `${job.progress}, ` : "";
    setStatus(`run ${id}: ${job.status} (${step}${((Date.now() - started) / 1000).toFixed(0)} s)`,
      job.status === "failed" ? "errors" : "");
    if (job.status === "done") { show(id, job.report, job.verdict_sentence); loadRuns(); return; }
    if (job.status === "failed") { showErrors(job.errors); loadRuns(); return; }
    await sleep(700);
  }
}

async function loadRuns() {
  const t = $("runs");
  let page;
  try {
    page = await getJSON("/api/gap?limit=20");
  } catch (e) {
    $("runs-empty").hidden = false;
    $("runs-empty").textContent = `Could not load the runs: ${e.message}.`;
    return;
  }
  t.textContent = "";
  $("runs-empty").hidden = page.items.length > 0;
  $("runs-empty").textContent = "No runs yet.";
  if (!page.items.length) return;
  const head = t.appendChild(el("tr"));
  for (const h of ["measurement", "status", "verdict", "submitted", "actions"]) head.appendChild(el("th", { class: "text" }, h));
  for (const run of page.items) {
    const tr = t.appendChild(el("tr", { "data-run": run.id }));
    tr.append(el("td", { class: "text" }, run.name), el("td", { class: "text" }, run.status),
      el("td", { class: "text" }, run.verdict || "–"), el("td", { class: "text" }, new Date(run.created_at).toLocaleString("en-GB")));
    const link = el("a", { href: `?run=${encodeURIComponent(run.id)}` }, "show");
    link.addEventListener("click", (ev) => { ev.preventDefault(); showErrors([]); follow(run.id); });
    const remove = el("button", { type: "button", class: "secondary", "aria-label": `delete the run ${run.name}` }, "delete");
    remove.addEventListener("click", () => deleteRun(run));
    const actions = tr.appendChild(el("td", { class: "text" }));
    actions.append(link, " ", remove);
  }
}

async function deleteRun(run) {
  if (!window.confirm(`Delete the model-gap run "${run.name}" and its report?`)) return;
  try {
    await deleteJSON(runUrl(run.id));
  } catch (e) {
    setStatus(`run ${run.id} not deleted: ${e.message}`, "errors");
    return;
  }
  if (named() === run.id) {
    // it was on screen (or being followed): its result, links and address are gone too
    current++;
    hideResult();
    window.history.replaceState(null, "", window.location.pathname);
  }
  setStatus(`run ${run.id} deleted`);
  loadRuns();
}

function hideResult() {
  $("result").hidden = true;
  delete $("verdict").dataset.verdict;
  for (const id of ["html-link", "system-link", "study-link"]) $(id).href = "#";
}

// ---- the effects in words: noun phrases for headings and rivals (the verdict's sentence
// comes from the API, solver/gap/report.py verdict_sentence) ----

const ALONG = { all: "in every direction", axial: "along its axis" };
const along = (axis) => (axis ? ALONG[axis] ?? `along ${axis}` : "");

function names(list) {
  return list.length <= 1 ? list.join("") : `${list.slice(0, -1).join(", ")} and ${list[list.length - 1]}`;
}
const capital = (text) => text.charAt(0).toUpperCase() + text.slice(1);

// The effect as a noun phrase: "a compliant bracket behind LHM" (headings, rivals).
export function effectName(eff) {
  const who = eff.mounts?.length ? names(eff.mounts) : eff.mount || "";
  switch (eff.type) {
    case "mount_stiffness_scale": return `${who}'s stiffness ${along(eff.axis)}`.trim();
    case "frequency_stiffening": return `${who}'s stiffness rising with frequency`;
    case "damping": return `${who}'s damping`;
    case "hydraulic_mount": return `a hydromount at ${who} ${along(eff.axis)}`.trim();
    case "bracket_compliance": return `a compliant bracket behind ${who}`;
    case "body_mode": return "a flexible body mode";
    case "powertrain_inertia": return "the powertrain's inertia";
    case "excitation": return eff.variant === "force" ? "an extra order-2 force" : "the gas torque";
    case "extra_path": return "an extra path from the powertrain to the body";
    default: return eff.label || eff.type;
  }
}

function parameterTable(eff) {
  const t = el("table", { class: "data" });
  t.appendChild(el("tr")).append(el("th", {}, "parameter"), el("th", {}, "value"), el("th", {}, "1σ"),
    el("th", {}, "unit"), el("th", {}, ""));
  for (const [k, p] of Object.entries(eff.parameters)) {
    const info = gapParameterInfo(k, p.unit);
    // a 1σ as large as the value: the data do not fix this parameter (solver/gap/naming.py)
    const unfixed = p.identified === false ? "not identified (1σ ≥ |value|)" : "";
    t.appendChild(el("tr", { "data-name": k, ...(unfixed ? { class: "unidentified" } : {}) })).append(
      el("td", { class: "text", title: k }, info.label),
      el("td", {}, gapValue(p.value, p.std, info.scale, 4)), el("td", {}, gapValue(p.std, undefined, info.scale, 2)),
      el("td", { class: "text" }, info.unit === "–" ? "" : info.unit), el("td", { class: "text" }, unfixed));
  }
  return t;
}

// rep: the run's report; sentence: the verdict in words (GET /api/gap/{id} verdict_sentence)
function show(id, rep, sentence) {
  $("result").hidden = false;
  const v = $("verdict");
  v.className = "verdict " + rep.verdict;
  v.dataset.verdict = rep.verdict;
  v.textContent = sentence || `Verdict: ${rep.verdict}.`;
  const box = $("effects"), stats = $("gap-stats");
  box.textContent = "";
  stats.textContent = "";
  const line = (text) => stats.appendChild(el("li", {}, text));
  for (const eff of rep.effects || []) {
    box.appendChild(el("p", { class: "effect-title" }, capital(effectName(eff)) + (eff.variant ? ` (${eff.variant})` : "")));
    box.appendChild(el("div", { class: "scroll-x" })).appendChild(parameterTable(eff));  // a narrow screen scrolls the table, not the page
    const main = gapParameterInfo(eff.main.name);
    line(`${capital(effectName(eff))} (${eff.label}): ΔBIC ${fmt(eff.dbic, 5)}; χ² ${fmt(eff.chi2, 6)} with ${eff.n_parameters} fitted parameters; ` +
      `${main.label} ${gapValue(eff.main.value, undefined, main.scale, 5)} ± ${gapValue(eff.main.std, undefined, main.scale, 2)}` +
      `${main.unit === "–" ? "" : " " + main.unit}.`);
    const d = eff.deformation;
    if (d && d.p_value !== null && d.p_value !== undefined) {
      line(`Deformation of the chassis at the measured points: χ² ${fmt(d.statistic, 3)} on ${d.dof} ` +
        `degrees of freedom, p = ${fmt(d.p_value, 2)} (a body mode needs p < 0.001); ${fmt(100 * d.rigid_share, 3)} % of the shape is a rigid motion.`);
    }
  }
  for (const d of rep.discriminating_measurements || []) {
    const rival = (rep.ambiguous_with || []).find((x) => x.label === d.rival);
    box.appendChild(el("p", {}, `To tell it from ${rival?.type ? effectName(rival) : d.rival}, measure: ` + d.in_sweep.concat(d.extended.slice(0, 1)).map((x) =>
      `${x.channel}${x.measured ? " (measured)" : ""}, ${fmt(x.separation_sigma, 3)} σ apart` +
      (x.rpm_range ? ` at ${fmt(x.rpm_range[0], 4)}–${fmt(x.rpm_range[1], 4)} rpm` : "")).join("; ")));
  }
  if ((rep.ambiguous_with || []).length) {
    line("Not told apart: " + rep.ambiguous_with.map((x) => `${x.label} (ΔBIC ${fmt(x.dbic, 5)})`).join(", ") + ".");
  }
  if (rep.remaining) {
    const u = rep.remaining;
    line(`${rep.verdict === "partial" ? "Partial" : "Left after the effects"}: the first effect removes ${fmt(100 * rep.first_effect_removed, 3)} % of the excess χ²; after all effects ` +
      `reduced χ² ${fmt(u.reduced_chi2)}, runs z ${fmt(u.runs_z, 3)}.`);
  }
  if (rep.unexplained) {
    const u = rep.unexplained;
    line(`Unexplained: reduced χ² ${fmt(u.reduced_chi2)}, runs z ${fmt(u.runs_z, 3)}; channels with a smooth trend: ` +
      `${(u.structured_channels || []).join(", ") || "–"}.`);
  }
  if ((rep.runner_ups || []).length) {
    line("Runner-ups: " + rep.runner_ups.slice(0, 4).map((x) => `${x.label} (ΔBIC ${fmt(x.dbic, 4)})`).join(", ") + ".");
  }
  line(`ΔBIC threshold ${fmt(rep.threshold_dbic, 3)}, ambiguity margin ${fmt(rep.ambiguity_margin, 3)}.`);
  $("chi2").textContent = `Reduced χ²: ${fmt(rep.before.reduced_chi2)} → ${fmt(rep.after.reduced_chi2)} ` +
    `(noise band ${fmt(rep.after.consistent_band[0], 3)}–${fmt(rep.after.consistent_band[1], 3)}); run time ${fmt(rep.elapsed_s, 2)} s.`;
  $("html-link").href = `/api/gap/${encodeURIComponent(id)}/report.html`;
  $("system-link").href = `/api/gap/${encodeURIComponent(id)}/system.json`;
  $("study-link").href = `/?gap=${encodeURIComponent(id)}#submit-title`;
  table(rep);
  overlays(id, rep);
}

function table(rep) {
  const t = $("gap-table");
  t.textContent = "";
  const labels = rep.before.table.band_labels;
  const head = t.appendChild(el("tr"));
  head.appendChild(el("th", { class: "text" }, "channel"));
  for (const l of ["all"].concat(labels)) head.appendChild(el("th", { colspan: 2 }, l));
  rep.before.table.channels.forEach((r0, i) => {
    const r1 = rep.after.table.channels[i];
    const tr = t.appendChild(el("tr"));
    const name = tr.appendChild(el("td", { class: "text" })).appendChild(
      el("button", { type: "button", class: "link", title: "show its overlay" }, r0.channel));
    name.addEventListener("click", () => showChannel(r0.channel));
    const cells = [[r0, r1]].concat(labels.map((l) => [r0.bands[l], r1.bands[l]]));
    for (const [a, b] of cells) {
      tr.appendChild(el("td", { class: b.chi2_per_dof > 2 ? "bad" : "ok" }, `${fmt(a.chi2_per_dof, 3)} → ${fmt(b.chi2_per_dof, 3)}`));
      tr.appendChild(el("td", {}, `${fmt(a.db_error, 2)} → ${fmt(b.db_error, 2)} dB`));
    }
  });
}

// The overlays: one chart, the channel from the menu (first the one the nominal model fitted
// worst); a click on a channel in the gap table shows it too.
let overlayData = null;
async function overlays(id, rep) {
  const menu = $("overlay-channel"), note = $("overlay-note");
  overlayData = null;
  menu.textContent = "";
  clearOverlay($("overlay"));
  note.textContent = "loading the overlays…";
  let data;
  try {
    data = await getJSON(`${runUrl(id)}/overlays`);
  } catch (e) {
    note.textContent = `Could not load the overlays: ${e.message}.`;
    return;
  }
  if (named() !== id) return;  // another run is on screen by now
  const fits = new Map(rep.before.table.channels.map((r, i) => [r.channel, [r.chi2_per_dof, rep.after.table.channels[i].chi2_per_dof]]));
  data.channels.forEach((ch, i) => menu.appendChild(el("option", { value: String(i) }, channelOption(ch, fits.get(ch.channel)))));
  const worst = data.channels.reduce((best, ch, i) => ((fits.get(ch.channel)?.[0] ?? 0) > (fits.get(data.channels[best].channel)?.[0] ?? 0) ? i : best), 0);
  menu.value = String(worst);
  note.textContent = data.phase_reference === "unknown"
    ? "The phase reference of this measurement is unknown: each model's phases are turned by the one common angle that fits the data best."
    : "";
  overlayData = data;
  redrawOverlay();
}
function redrawOverlay() {
  if (!overlayData) return;
  drawOverlay($("overlay"), overlayData, Number($("overlay-channel").value), $("overlay-x").value);
}
$("overlay-channel").addEventListener("change", redrawOverlay);
$("overlay-x").addEventListener("change", redrawOverlay);
function showChannel(name) {
  const i = overlayData?.channels.findIndex((c) => c.channel === name) ?? -1;
  if (i < 0) return;
  $("overlay-channel").value = String(i);
  redrawOverlay();
  $("overlays-title").scrollIntoView({ block: "start" });
}

// gap.html?example=NAME preselects an example and runs it (links from docs and demos);
// gap.html?run=ID shows a stored run.
loadRuns();
loadExamples().then(() => {
  const query = new URLSearchParams(window.location.search);
  const name = query.get("example"), run = query.get("run");
  if (run) follow(run);
  else if (name) {
    $("example").value = name;
    if ($("example").value === name) submit();
    else setStatus(`Unknown example "${name}": pick one from the list.`, "errors");
  }
});
