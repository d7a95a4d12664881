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

// "Add a design": the address with one more entry (the page then loads anew).
function wireAdd(refs) {
  $("#add-form").addEventListener("submit", (ev) => {
    ev.preventDefault();
    const token = $("#add-design").value.trim();
    const ref = parseToken(token);
    const status = (text) => setStatus($("#add-status"), text, "errors");
    if (!ref) return status(`"${token}" names no design: k<Pareto design> or g<generation>i<design>`);
    if (refs.some((r) => refToken(r) === refToken(ref))) return status(`${token} is compared already`);
    if (refs.length >= MAX_COMPARED) return status(`at most ${MAX_COMPARED} designs`);
    window.location.href = compareUrl(studyId, [...refs, ref]);
  });
}

async function main() {
  if (studyId === null) return fail("No study in the address: pick the designs to compare on a study's page.");
  $("#back").href = `/study.html?id=${studyId}`;
  $("#crumb-study").href = `/study.html?id=${studyId}`;
  $("#crumb-study").textContent = `study ${studyId}`;
  const { refs, error } = parseDesigns(q.get("designs"));
  if (error) return fail(error);
  wireAdd(refs);
  let study, pareto;
  try {
    [study, pareto] = await Promise.all([api.study(studyId), api.pareto(studyId)]);
  } catch (e) {
    return fail(`Could not load study ${studyId}: ${e.message}.`);
  }
  const loaded = await loadAll(refs);
  const designs = loaded.filter((l) => l.design).map((l) => l.design);
  const missing = loaded.filter((l) => l.error);
  if (!designs.length) return fail(`Could not load any of the designs: ${missing.map((m) => `${refToken(m.ref)} (${m.error})`).join("; ")}.`);
  document.title = `mountopt · compare ${designs.length} designs · ${study.name}`;
  $("#title").textContent = `Comparison of ${designs.length} design${designs.length === 1 ? "" : "s"}`;
  setStatus($("#summary-line"), `${study.name} · ${designs.map((d) => d.title).join(", ")}`);
  showNotes(designs, missing);
  const constraint = deflectionConstraint(study.constraint_names);
  $("#compare-table").replaceChildren(compareTable(studyId, designs, pareto.objective_names, constraint));
  await drawSweep($("#compare-sweep"), designs);
  await drawCloud($("#compare-cloud"), designs);
  await drawDeflections($("#compare-loadcases"), designs, constraint);
  await drawContributionBars($("#compare-contrib"), designs);
  window.__designs = designs;
  document.body.dataset.ready = "1";
}

main().catch((e) => {
  fail(`Could not show the comparison: ${e.message}.`);
  console.warn(e);
});
