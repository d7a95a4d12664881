// The study page: loads the study, its Pareto front and its stored generations, and wires
// the menus, the charts, the brushing and the table together. A box or lasso selection on
// the scatter filters the table and the other charts like the brushing; hovering a table
// row rings its point in the scatter and the MEAN/STDV charts, hovering a diamond marks its row.
// The designs to compare (compare.html, at most MAX_COMPARED): the table's ticked Pareto
// designs and the designs shift-clicked on the scatter, of any generation.
import { api } from "./api.js";
import { $, el, params, setStatus } from "./dom.js";
import { Brush, StudyData, paretoDesignQuery, xKey } from "./study-data.js";
import { ParetoScatter } from "./charts/pareto-scatter.js";
import { drawSplom } from "./charts/splom.js";
import { ParallelCoordinates } from "./charts/parcoords.js";
import { drawHistory } from "./charts/history.js";
import { drawRobustness, highlightRobustness } from "./charts/robustness.js";
import { ParetoTable } from "./pareto-table.js";
import { download, paretoCsv } from "./export.js";
import { MAX_COMPARED, compareUrl, refToken } from "./compare/refs.js";
import { withUnit, fmt } from "./units.js";

const t0 = performance.now();
const timings = (window.__viewerTimings = {});
const rawId = params().get("id");
const studyId = /^\d+$/.test(rawId ?? "") ? Number(rawId) : NaN;
const ACTIVE = ["queued", "running"];
const WATCH_MS = 3000;
const brush = new Brush();
let data = null;
let redrawTimer = null;
// the scatter's box or lasso selection: null, or {rows: Set of stored rows, pareto: Set of Pareto k}
let selection = null;
// stored designs off the table picked for the comparison: [{ref: {gen, i}, label}]
let picked = [];

const scatter = new ParetoScatter($("#scatter"), openDetail, {
  onHover: (k) => table.mark(k),
  onSelect: (hits) => { selection = hits && selectionOf(hits); redrawOthers(); },
});
const parcoords = new ParallelCoordinates($("#parcoords"), (ranges) => {
  brush.clear();
  for (const [key, r] of ranges) brush.set(key, r);
  scheduleRedraw();
});
const table = new ParetoTable($("#pareto-table"), {
  studyId,
  onHover: (k) => { scatter.highlight(k); highlightRobustness($("#robustness"), k); },
  limit: () => MAX_COMPARED - picked.length,
  onCompareChange: (chosen) => {
    showCompareStatus();
    // "ticked designs only" is offered while a design is ticked
    $("#export-ticked-box").hidden = !chosen.length;
    if (!chosen.length) $("#export-ticked").checked = false;
  },
});

// ------------------------------------------------------------------ comparison

// The chosen designs as design references (compare/refs.js), the table's ticks first.
function compareRefs() {
  const pareto = table.chosen.map((k) => (data.pareto.source === "final" ? { k } : { gen: data.pareto.generation, i: k }));
  return [...pareto, ...picked.map((p) => p.ref)];
}

// The stored row of a picked design in the current data (a running study's update rebuilds the rows).
function storedRow(ref) {
  for (let r = 0; r < data.n; r++) if (data.cols.gen[r] === ref.gen && data.cols.idx[r] === ref.i) return r;
  return -1;
}

function showCompareStatus(extra = "") {
  const names = [...table.chosen.map((k) => `#${k}`), ...picked.map((p) => p.label)];
  scatter.markChosen({ pareto: [...table.chosen], stored: picked.map((p) => storedRow(p.ref)).filter((r) => r >= 0) });
  $("#compare").disabled = names.length < 2;
  const zip = $("#systems-zip");  // GET /api/studies/{id}/systems.zip (docs/viewer.md)
  zip.hidden = names.length < 1;
  zip.href = `/api/studies/${studyId}/systems.zip?designs=${compareRefs().map(refToken).join(",")}`;
  zip.setAttribute("download", `study-${studyId}-systems.zip`);
  const text = names.length ? `chosen for comparison (${names.length} of at most ${MAX_COMPARED}): ${names.join(", ")}` : "";
  setStatus($("#table-status"), [text, extra].filter(Boolean).join(" · "));
}

// A shift-click on the scatter: a Pareto diamond ticks (or unticks) its row, any other
// design joins (or leaves) the comparison.
function togglePick(hit) {
  if (hit.kind === "pareto") return table.toggle(hit.k, !table.chosen.includes(hit.k));
  const k = data.lastGeneration === data.cols.gen[hit.i] && data.pareto.source === "final" ? paretoIndexOf(hit.i) : null;
  if (k !== null) return table.toggle(k, !table.chosen.includes(k));
  const ref = { gen: data.cols.gen[hit.i], i: data.cols.idx[hit.i] };
  const at = picked.findIndex((p) => p.ref.gen === ref.gen && p.ref.i === ref.i);
  if (at >= 0) picked.splice(at, 1);
  else if (picked.length + table.chosen.length >= MAX_COMPARED) return showCompareStatus(`at most ${MAX_COMPARED} designs: untick one first`);
  else picked.push({ ref, label: `generation ${ref.gen} design ${ref.i}` });
  showCompareStatus();
}

// ---------------------------------------------------------------- selection state

function view() {
  const find = (id) => {
    const v = $(id).value;
    return v === "generation" ? "generation" : data.objectives.find((o) => o.name === v) || data.objectives[0];
  };
  return { x: find("#x-objective"), y: find("#y-objective"), color: find("#color-objective") };
}

// The stored rows and Pareto designs the brushing leaves and, unless `all`, of them those
// of the scatter's selection (the scatter itself shows all, the selection as selected points).
function visibleRows(all = false) {
  if (!data.n) return [];
  const last = $("#generation-filter").value === "last" ? data.lastGeneration : null;
  const gen = data.cols.gen, sel = all ? null : selection;
  const keep = last === null && !sel ? null : (i) => (last === null || gen[i] === last) && (!sel || sel.rows.has(i));
  return brush.select(data.cols, data.n, keep);
}

function visibleParetoRows(all = false) {
  const sel = all ? null : selection, k = data.paretoCols.k;
  return brush.select(data.paretoCols, data.pareto.designs.length, sel && ((r) => sel.pareto.has(k[r])));
}

// The selected points as designs: a dot stands for every stored row of its design, a
// diamond for its Pareto design and the stored rows of the same design variables.
function selectionOf(hits) {
  const pareto = new Set(hits.filter((h) => h.kind === "pareto").map((h) => h.k));
  const same = new Set(hits.filter((h) => h.kind === "design").map((h) => data.sameAs[h.i]));
  const keys = data.variables.map((v) => xKey(v.name));
  const key = (c, i) => keys.map((name) => c[name][i]).join(",");
  const front = new Set();
  for (let r = 0; r < data.pareto.designs.length; r++) if (pareto.has(data.paretoCols.k[r])) front.add(key(data.paretoCols, r));
  const rows = new Set();
  for (let i = 0; i < data.n; i++) {
    if (same.has(data.sameAs[i]) || (data.onFront[i] && front.has(key(data.cols, i)))) rows.add(i);
  }
  return { rows, pareto, designs: same.size + pareto.size };
}

function baseRows() {
  if (!data.n) return [];
  if ($("#generation-filter").value !== "last") return Array.from({ length: data.n }, (_, i) => i);
  const out = [];
  for (let i = 0; i < data.n; i++) if (data.cols.gen[i] === data.lastGeneration) out.push(i);
  return out;
}

function parcoordsVariables() {
  const mode = $("#parcoords-vars").value;
  const paths = data.variables.map((v) => v.name);
  if (mode === "none") return [];
  if (mode === "stiffness") return paths.filter((p) => /\.k0(\[|$)/.test(p));
  if (mode === "position") return paths.filter((p) => /\.position\[/.test(p));
  return paths;
}

// ------------------------------------------------------------------------ drawing

function showBrushStatus(rows, prow) {
  const counts = `${rows.length} of ${data.n} designs, ${prow.length} of ${data.pareto.designs.length} Pareto designs`;
  const parts = [];
  if (selection) parts.push(`selected on the scatter: ${selection.designs} design${selection.designs === 1 ? "" : "s"}`);
  if (brush.active || selection) parts.push(`${brush.active ? "brushed" : "shown"}: ${counts}`);
  setStatus($("#brush-status"), parts.join(" · "));
  $("#clear-brush").disabled = !brush.active && !selection;
}

function drawScatter() {
  const rows = visibleRows(), prow = visibleParetoRows();
  showBrushStatus(rows, prow);
  return scatter.draw(data, view(), visibleRows(true), visibleParetoRows(true), selection).then(() => ({ rows, prow }));
}

// The table and the charts other than the scatter (a selection on it leaves it as it is).
async function redrawOthers() {
  if (!data) return;
  const rows = visibleRows(), prow = visibleParetoRows();
  showBrushStatus(rows, prow);
  table.draw(data, prow);
  if (data.n) {
    await drawRobustness($("#robustness"), data, rows, prow);
    await drawSplom($("#splom"), data, rows, prow);
  }
}

async function redrawFiltered() {
  const { rows, prow } = await drawScatter();
  table.draw(data, prow);
  if (data.n) {
    await drawRobustness($("#robustness"), data, rows, prow);
    await drawSplom($("#splom"), data, rows, prow);
  }
}

function scheduleRedraw() {
  clearTimeout(redrawTimer);
  redrawTimer = setTimeout(redrawFiltered, 120);
}

const idle = () => new Promise((resolve) => setTimeout(resolve, 0));

// The scatter of all designs first (the table of the Pareto designs is already up): then
// the page is interactive; the other charts follow, each after a turn of the event loop so
// that input is never blocked long.
async function drawAll() {
  await drawScatter();
  timings.interactive = performance.now() - t0;
  document.body.dataset.interactive = "1";
  await idle();
  if (!data.n) return;
  await drawHistory($("#history"), data.history());
  timings.history = performance.now() - t0;
  await idle();
  await drawRobustness($("#robustness"), data, visibleRows(), visibleParetoRows());
  timings.robustness = performance.now() - t0;
  await idle();
  await parcoords.draw(data, baseRows(), view().color, parcoordsVariables());
  timings.parcoords = performance.now() - t0;
  await idle();
  await drawSplom($("#splom"), data, visibleRows(), visibleParetoRows());
  timings.splom = performance.now() - t0;
}

// ------------------------------------------------------------------------- export

// The CSV of what the table shows (export.js): its rows, brushed and in its order (with
// "ticked designs only", those of them ticked for compare), in display units or in SI.
function exportTable() {
  const si = $("#export-si").checked;
  const ticked = $("#export-ticked").checked && table.chosen.length > 0;
  const { columns, designs: shown } = table.shown();
  const designs = ticked ? shown.filter((d) => table.chosen.includes(d.k)) : shown;
  const filename = `study-${studyId}-pareto${si ? "-si" : ""}.csv`;
  download(filename, paretoCsv(columns, designs, { si }));
  const which = ticked ? "ticked" : brush.active ? "brushed" : "Pareto";
  setStatus($("#export-status"), `${filename}: ${designs.length} ${which} design${designs.length === 1 ? "" : "s"}, ${si ? "SI" : "display"} units`);
}

// ------------------------------------------------------------------------ picking

function openDetail(hit, event) {
  if (event?.shiftKey) return togglePick(hit);
  if (hit.kind === "pareto") {
    window.location.href = `/design.html?study=${studyId}&${paretoDesignQuery(data.pareto, hit.k)}`;
    return;
  }
  const gen = data.cols.gen[hit.i], idx = data.cols.idx[hit.i];
  const k = gen === data.lastGeneration && data.pareto.source === "final" ? paretoIndexOf(hit.i) : null;
  window.location.href = k !== null ? `/design.html?study=${studyId}&k=${k}` : `/design.html?study=${studyId}&gen=${gen}&i=${idx}`;
}

// A stored design of the last generation that is a final Pareto design (same variables).
function paretoIndexOf(i) {
  const keys = data.variables.map((v) => xKey(v.name));
  for (let r = 0; r < data.pareto.designs.length; r++) {
    if (keys.every((key) => data.paretoCols[key][r] === data.cols[key][i])) return data.paretoCols.k[r];
  }
  return null;
}

// ------------------------------------------------------------------------- set-up

// The menus' options; the reader's choices stay when a running study is redrawn.
function fillMenus() {
  const options = (extra = []) => [...data.objectives.map((o) => el("option", { value: o.name }, withUnit(o))), ...extra];
  const names = data.objectives.map((o) => o.name);
  const fill = (id, opts, fallback) => {
    const menu = $(id), before = menu.value;
    menu.replaceChildren(...opts);
    menu.value = before && opts.some((o) => o.value === before) ? before : fallback;
  };
  fill("#x-objective", options(), names[0]);
  fill("#y-objective", options(), names[Math.min(1, names.length - 1)]);
  fill("#color-objective", options([el("option", { value: "generation" }, "Generation")]), names[Math.min(2, names.length - 1)] ?? "generation");
}

// Once: the handlers read the current `data`, which an update replaces.
function wireMenus() {
  for (const id of ["#x-objective", "#y-objective", "#color-objective"]) {
    $(id).addEventListener("change", () => {
      drawScatter();
      if (id === "#color-objective" && data.n) parcoords.draw(data, baseRows(), view().color, parcoordsVariables());
    });
  }
  $("#generation-filter").addEventListener("change", async () => {
    await parcoords.draw(data, baseRows(), view().color, parcoordsVariables());
    parcoords.emit();
  });
  $("#parcoords-vars").addEventListener("change", async () => {
    await parcoords.draw(data, baseRows(), view().color, parcoordsVariables());
    parcoords.emit();
  });
  $("#clear-brush").addEventListener("click", () => { parcoords.clear(); brush.clear(); selection = null; scheduleRedraw(); });
  $("#export").addEventListener("click", exportTable);
  $("#compare").addEventListener("click", () => { window.location.href = compareUrl(studyId, compareRefs()); });
}

function summary(study, pareto) {
  const hv = study.hypervolume === null ? "–" : fmt(study.hypervolume, 3);
  const source = pareto.source === "final" ? "final, re-evaluated" : `latest generation${study.status === "running" ? ", running" : ""}`;
  const parts = [`status ${study.status}`, study.algorithm ?? "nsga2", `${study.generations_done}/${study.generations_total} generations`,
    `population ${study.population ?? "?"}`, `${study.samples ?? "?"} samples per design`, `${study.n_evals} robust evaluations`,
    `hypervolume ${hv}`, pareto.source === "none" ? "no generation yet" : `${pareto.designs.length} Pareto designs (${source})`];
  if (data?.n) parts.push(`${data.distinctCount} distinct designs (${data.n} stored over the generations)${data.failed ? `, ${data.failed} with failed evaluations, not plotted` : ""}`);
  return parts.join(" · ");
}

// A study without a stored generation has nothing to draw yet: say why the charts are empty.
function waitingNote(study) {
  const note = $("#waiting");
  note.hidden = study.generations_done > 0;
  note.textContent = ACTIVE.includes(study.status)
    ? `Waiting for the first generation (the study is ${study.status}): this page updates itself when it is stored.`
    : `This study ended (${study.status}) before its first generation was stored: there is nothing to show.`;
}

// "45 s", "3 min 05 s", "2 h 10 min", as the list of studies writes an ETA (studies-page.js
// exports it, but importing that module would start the list page's polling here).
function duration(seconds) {
  const s = Math.max(0, Math.round(seconds));
  if (s < 60) return `${s} s`;
  if (s < 3600) return `${Math.floor(s / 60)} min ${String(s % 60).padStart(2, "0")} s`;
  return `${Math.floor(s / 3600)} h ${String(Math.floor((s % 3600) / 60)).padStart(2, "0")} min`;
}

// The phase of a queued or running study, for the bar. generations_done counts the stored
// generations (pymoo numbers them from 1), so with k of n done generation k + 1 is being
// evaluated; with all n stored the worker re-evaluates the final front on fresh samples,
// which has no percentage or ETA (an indeterminate bar). Null once the study has ended.
function progressPhase(study) {
  const done = study.generations_done, total = study.generations_total;
  const cancelling = study.cancel_requested ? " · cancel requested" : "";
  if (study.status === "queued") return { value: 0, text: `queued: waiting for a worker${cancelling}` };
  if (study.status !== "running") return null;
  if (total > 0 && done >= total) {
    return { value: null, text: `all ${total} generations done: re-evaluating the final front${cancelling}` };
  }
  const pct = Math.round((study.progress || 0) * 100);
  const eta = Number.isFinite(study.eta_s) ? ` · ETA ${duration(study.eta_s)}` : "";
  const text = done > 0
    ? `generation ${done} of ${total} done, generation ${done + 1} being evaluated · ${pct} %${eta}`
    : `generation 1 of ${total} being evaluated · ${pct} %${eta}`;
  return { value: pct, text: text + cancelling };
}

// The bar and its phase, updated in place on every poll (the text only when it changes: the
// phase is a live region); gone once the study has ended, when the summary gives its status.
function showProgress(study) {
  const phase = progressPhase(study);
  const box = $("#progress-box"), bar = $("#study-progress"), line = $("#progress-phase");
  box.hidden = phase === null;
  document.body.dataset.progress = phase === null ? "ended" : phase.value === null ? "indeterminate" : String(phase.value);
  if (phase === null) return;
  if (phase.value === null) bar.removeAttribute("value"); // no value: an indeterminate bar
  else bar.value = phase.value;
  if (line.textContent !== phase.text) line.textContent = phase.text;
}

// The page cannot show the study: the reason and a way back, instead of empty cards.
function fail(text) {
  setStatus($("#summary"), "");
  $("#page-error").replaceChildren(text, " ", el("a", { href: "/" }, "Back to the list of studies"));
  $("#page-error").hidden = false;
  document.body.dataset.ready = "error";
}

// The study, its front and its stored generations, all requested at once: the server
// prepares the (large) populations while the browser draws the first view of the front.
async function fetchStudy() {
  const populations = api.population(studyId).then((value) => ({ value }), (error) => ({ error }));
  const [study, pareto] = await Promise.all([api.study(studyId), api.pareto(studyId)]);
  return { study, pareto, populations };
}

async function show({ study, pareto, populations }) {
  timings.fetched ??= performance.now() - t0;
  document.title = `mountopt · ${study.name}`;
  $("#title").textContent = `Study ${study.id}: ${study.name}`;
  $("#crumb").textContent = `study ${study.id}`;
  data = new StudyData(study, pareto);
  selection = null; // its rows are of the data it was made from
  fillMenus();
  setStatus($("#summary"), summary(study, pareto));
  waitingNote(study);
  showProgress(study);
  await drawScatter();
  timings.paretoDrawn ??= performance.now() - t0;
  // The table only once the populations are in: laying out its thousands of cells keeps the
  // main thread from reading their body (measured: 0.5–0.9 s later).
  try {
    const { value, error } = await populations;
    if (error) throw error;
    data.setColumns(value, study.history);
  } catch (e) {
    console.warn("binary populations unavailable, reading the JSON generations:", e.message);
    data.setGenerations(await api.generations(studyId));
  }
  timings.generationsLoaded ??= performance.now() - t0;
  table.draw(data, visibleParetoRows());
  $("#export").disabled = false;
  setStatus($("#summary"), summary(study, pareto));
  await drawAll();
}

async function load() {
  if (!rawId) return fail("No study id in the address: open a study from the list.");
  if (!(studyId > 0)) return fail(`"${rawId}" is not a study id: open a study from the list.`);
  let fetched;
  try {
    fetched = await fetchStudy();
  } catch (e) {
    return fail(`Could not load study ${studyId}: ${e.message}.`);
  }
  $("#csv").href = api.csvUrl(studyId);
  $("#csv").setAttribute("download", `study-${studyId}-pareto-stored.csv`);
  wireMenus();
  await show(fetched);
  timings.complete = performance.now() - t0;
  document.body.dataset.ready = "1";
  watch(fetched.study);
}

// While a study runs, fetch it again when a new generation is stored (or its status
// changes) and redraw in place: the menus, the brushing, the table's sort and the
// compare ticks are the reader's and stay (a reload would reset them).
let lastSeen = new Date(); // when the page last heard from the server

function watch(study) {
  if (!ACTIVE.includes(study.status)) return;
  setTimeout(async () => {
    let latest = study;
    try {
      const now = await api.study(studyId);
      if (now.generations_done !== study.generations_done || now.status !== study.status) {
        const fetched = await fetchStudy();
        await show(fetched);
        latest = fetched.study;
        document.body.dataset.updates = String(Number(document.body.dataset.updates || 0) + 1);
      } else {
        showProgress(now); // e.g. a new ETA, or a cancel request
      }
      lastSeen = new Date();
      $("#stale").hidden = true;
    } catch (e) {
      // say so on the page: a silent failure would leave "running" on screen as if it were news
      $("#stale").textContent = `Could not update the study (${e.message}); trying again every ${WATCH_MS / 1000} s. `
        + `What is shown is from ${lastSeen.toLocaleTimeString()}.`;
      $("#stale").hidden = false;
    }
    watch(latest);
  }, WATCH_MS);
}

window.__viewer = { get data() { return data; }, get selection() { return selection; }, get picked() { return picked; },
  parcoords, scatter, table, brush };

load().catch((e) => {
  fail(`Could not show study ${studyId}: ${e.message}.`);
  console.warn(e);
});
