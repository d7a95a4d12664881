// The compare page: up to eight designs of one study (final Pareto designs and stored
// generation designs alike, compare/refs.js) in one table and in overlaid charts, one colour
// per design. A design that cannot be loaded is named and left out; the others are shown.
import { api } from "../api.js";
import { $, el, params, setStatus } from "../dom.js";
import { loadDesign } from "../design/source.js";
import { deflectionConstraint } from "../design/load-cases.js";
import { drawCloud, drawSweep } from "../design/response.js";
import { validityNotes } from "../design/validity.js";
import { drawContributionBars, drawDeflections } from "./charts.js";
import { MAX_COMPARED, compareUrl, parseDesigns, parseToken, refToken } from "./refs.js";
import { compareTable } from "./table.js";

const q = params();
const studyId = /^\d+$/.test(q.get("study") ?? "") ? Number(q.get("study")) : null;

function fail(text) {
  setStatus($("#summary-line"), "");
  const back = studyId ? el("a", { href: `/study.html?id=${studyId}` }, `Back to study ${studyId}`) : el("a", { href: "/" }, "Back to the list of studies");
  $("#page-error").replaceChildren(text, " ", back);
  $("#page-error").hidden = false;
  document.body.dataset.ready = "error";
}

// Each design, or the reason it could not be loaded.
async function loadAll(refs) {
  const settled = await Promise.allSettled(refs.map((ref) => loadDesign(studyId, ref)));
  return settled.map((s, n) => (s.status === "fulfilled" ? { design: s.value } : { ref: refs[n], error: s.reason?.message ?? String(s.reason) }));
}

function showNotes(designs, missing) {
  const notes = missing.map((m) => `Not shown: ${refToken(m.ref)} (${m.error}).`);
  if (designs.some((d) => d.ref.k === undefined)) {
    notes.push("A design of a stored generation is no final Pareto design: its statistics are the optimisation's estimates of its generation.");
  }
  for (const d of designs) for (const n of validityNotes(d)) notes.push(`${d.title}: ${n.text}`);
  $("#notice").hidden = !notes.length;
  $("#notice").textContent = notes.join(" ");
}

// The comparison as the address names it: every entry in its order, each loaded design or
// the reason it could not be loaded. Removing a design rewrites both.
const state = { refs: [], loaded: [], study: null, pareto: null };

// "Add a design": the address with one more entry (the page then loads anew).
function wireAdd() {
  $("#add-form").addEventListener("submit", (ev) => {
    ev.preventDefault();
    const refs = state.refs;
    const token = $("#add-design").value.trim();
    const ref = parseToken(token);
    const status = (text) => setStatus($("#add-status"), text, "errors");
    if (!ref) return status(`"${token}" names no design: k<Pareto design> or g<generation>i<design>`);
    if (refs.some((r) => refToken(r) === refToken(ref))) return status(`${token} is compared already`);
    if (refs.length >= MAX_COMPARED) return status(`at most ${MAX_COMPARED} designs`);
    window.location.href = compareUrl(studyId, [...refs, ref]);
  });
}

// A design leaves the comparison: out of the address (no new history entry, no reload) and
// out of the table and every chart, which are drawn again for the designs that stay.
async function removeDesign(ref) {
  const token = refToken(ref);
  const at = state.loaded.filter((l) => l.design).findIndex((l) => refToken(l.design.ref) === token);
  state.refs = state.refs.filter((r) => refToken(r) !== token);
  state.loaded = state.loaded.filter((l) => refToken(l.design ? l.design.ref : l.ref) !== token);
  history.replaceState(history.state, "", compareUrl(studyId, state.refs));
  await render();
  // the keyboard stays in the table: on the next design's remove button, else the last one's
  const buttons = document.querySelectorAll(".compare-table button.remove-design");
  (buttons[Math.min(at, buttons.length - 1)] ?? $("#title")).focus();
}

// The table, the notes and the charts of the designs loaded (again after a removal).
async function render() {
  const { study, pareto } = state;
  const designs = state.loaded.filter((l) => l.design).map((l) => l.design);
  const missing = state.loaded.filter((l) => l.error);
  document.body.dataset.ready = "";
  document.title = `mountopt · compare ${designs.length} designs · ${study.name}`;
  $("#title").textContent = `Comparison of ${designs.length} design${designs.length === 1 ? "" : "s"}`;
  $("#title").tabIndex = -1;  // focus lands here when the last remove button goes
  setStatus($("#summary-line"), `${study.name} · ${designs.map((d) => d.title).join(", ")}`);
  showNotes(designs, missing);
  const constraint = deflectionConstraint(study.constraint_names);
  const onRemove = designs.length > 1 ? removeDesign : null;  // the last design stays
  $("#compare-table").replaceChildren(compareTable(studyId, designs, pareto.objective_names, constraint, onRemove));
  await drawSweep($("#compare-sweep"), designs);
  await drawCloud($("#compare-cloud"), designs);
  await drawDeflections($("#compare-loadcases"), designs, constraint);
  await drawContributionBars($("#compare-contrib"), designs);
  window.__designs = designs;
  document.body.dataset.ready = "1";
}

async function main() {
  if (studyId === null) return fail("No study in the address: pick the designs to compare on a study's page.");
  $("#back").href = `/study.html?id=${studyId}`;
  $("#crumb-study").href = `/study.html?id=${studyId}`;
  $("#crumb-study").textContent = `study ${studyId}`;
  const { refs, error } = parseDesigns(q.get("designs"));
  if (error) return fail(error);
  state.refs = refs;
  wireAdd();
  try {
    [state.study, state.pareto] = await Promise.all([api.study(studyId), api.pareto(studyId)]);
  } catch (e) {
    return fail(`Could not load study ${studyId}: ${e.message}.`);
  }
  state.loaded = await loadAll(refs);
  const missing = state.loaded.filter((l) => l.error);
  if (missing.length === state.loaded.length) return fail(`Could not load any of the designs: ${missing.map((m) => `${refToken(m.ref)} (${m.error})`).join("; ")}.`);
  await render();
}

main().catch((e) => {
  fail(`Could not show the comparison: ${e.message}.`);
  console.warn(e);
});
