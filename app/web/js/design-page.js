// The design page: one design (a final Pareto design, or any stored design), optionally
// side by side with a second Pareto design (?vs=k).
import { api } from "./api.js";
import { $, el, params, setStatus } from "./dom.js";
import { loadDesign } from "./design/source.js";
import { drawLayout } from "./design/layout3d.js";
import { modalTable } from "./design/modal-table.js";
import { constraintLabel, deflectionConstraint, drawLoadCases, LMAX_NAME } from "./design/load-cases.js";
import { drawCloud, drawContributions, drawSweep } from "./design/response.js";
import { setupSensitivity } from "./design/sensitivity.js";
import { setupWhatIf } from "./design/what-if.js";
import { summaryTable } from "./design/summary.js";
import { showSystemFile } from "./design/system-file.js";
import { compareUrl } from "./compare/refs.js";
import { idleConverged, sampleCounts, unconvergedCases, validityNotes } from "./design/validity.js";

const t0 = performance.now();
const q = params();
// Whole numbers only: "abc" or "" must not become a request for design NaN or 0.
const whole = (name) => (/^\d+$/.test(q.get(name) ?? "") ? Number(q.get(name)) : null);
const studyId = whole("study");
const ref = q.has("k") ? { k: whole("k") } : { gen: whole("gen"), i: whole("i") };
const refValid = ref.k !== undefined ? ref.k !== null : ref.gen !== null && ref.gen >= 1 && ref.i !== null;
const vs = q.has("vs") ? whole("vs") : null;
// ?vs= is a design of the page's own front: a Pareto design k, or a member i of the page's generation
const vsRef = (v) => (ref.k !== undefined ? { k: v } : { gen: ref.gen, i: v });

function modalSection(designs) {
  $("#modal").replaceChildren(...designs.map((d) => el("div", { class: "modal-block", dataset: { design: d.title } },
    designs.length > 1 ? el("h3", {}, d.title) : "", modalTable(d.evaluation))));
}

// The designs of the page's front to compare with: the final Pareto designs beside a Pareto
// design, the latest generation's front beside one of its members, else none.
function comparable(pareto) {
  if (ref.k !== undefined) return pareto.source === "final" ? pareto.designs.filter((d) => d.k !== ref.k) : [];
  if (pareto.source !== "latest_generation" || pareto.generation !== ref.gen) return [];
  return pareto.designs.filter((d) => d.k !== ref.i);
}

async function fillCompareMenu(pareto) {
  const select = $("#compare-with");
  const label = (d) => (ref.k !== undefined ? `Pareto design #${d.k}` : `Design ${d.k} of generation ${ref.gen}`);
  const options = comparable(pareto);
  select.replaceChildren(el("option", { value: "" }, options.length ? "(none)" : "(no design of this front)"),
    ...options.map((d) => el("option", { value: String(d.k) }, `${label(d)}${d.feasible ? "" : " (infeasible)"}`)));
  select.disabled = !options.length && vs === null;
  if (vs !== null) select.value = String(vs);
  select.addEventListener("change", () => {
    const next = new URLSearchParams(window.location.search);
    if (select.value) next.set("vs", select.value); else next.delete("vs");
    window.location.search = next.toString();
  });
}

// The page cannot show the design: the reason and the way back, instead of empty cards.
function fail(text, { studyMissing = false } = {}) {
  setStatus($("#summary-line"), "");
  const back = studyId && !studyMissing ? el("a", { href: `/study.html?id=${studyId}` }, `Back to study ${studyId}`)
    : el("a", { href: "/" }, "Back to the list of studies");
  $("#page-error").replaceChildren(text, " ", back);
  $("#page-error").hidden = false;
  document.body.dataset.ready = "error";
}

// A second design that cannot be loaded spoils only the comparison: say so, show the first.
async function comparedDesign() {
  if (!q.has("vs")) return null;
  if (vs === null) return { error: `"${q.get("vs")}" is not a design number` };
  try {
    return { design: await loadDesign(studyId, vsRef(vs)) };
  } catch (e) {
    return { error: e.message };
  }
}

// Every number of the page that is no result, said once at the top (per design when comparing).
function showValidity(designs) {
  const notes = designs.flatMap((d) => validityNotes(d).map((n) => ({ ...n, text: designs.length > 1 ? `${d.title}: ${n.text}` : n.text })));
  const box = $("#validity");
  box.replaceChildren(...notes.map((n) => el("p", { class: n.kind }, n.text)));
  box.className = `validity ${notes.some((n) => n.kind === "failed") ? "failed" : "partial"}`;
  box.hidden = !notes.length;
}

function loadCaseNote(designs, constraint) {
  const parts = [`Black ticks: ${LMAX_NAME}, the deflection where an axis's force law reaches fmax; a reference, not a limit.`];
  parts.push(constraint ? `Red dashed: the study's ${constraintLabel(constraint)}${constraint.stat === "std" ? " (a STDV, not drawn)" : ""}.`
    : "The study has no max_mount_deflection constraint.");
  const failed = [...new Set(designs.flatMap(unconvergedCases))];
  if (failed.length) parts.push(`Hatched grey: ${failed.join(", ")}, whose statics did not converge (the last Newton iterate, cut off at the top).`);
  $("#lc-note").textContent = parts.join(" ");
}

function summaryLine(study, design) {
  const ev = design.evaluation;
  const s = sampleCounts(design);
  const parts = [study.name, design.feasible ? "feasible" : "infeasible"];
  if (s && s.valid < s.total) parts.push(s.valid ? `${s.valid} of ${s.total} samples valid` : "failed: no valid sample");
  if (ev && idleConverged(design)) parts.push(`bounce ${ev.modes.bounce_hz.toFixed(2)} Hz`, `TRA index ${ev.tra.index.toFixed(3)}`);
  return parts.join(" · ");
}

async function main() {
  if (!studyId) return fail("No study in the address: open a design from its study's page.");
  $("#back").href = `/study.html?id=${studyId}`;
  $("#crumb-study").href = `/study.html?id=${studyId}`;
  $("#crumb-study").textContent = `study ${studyId}`;
  if (!refValid) {
    return fail(q.get("gen") === "0" ? "Generations count from 1: gen=0 names no design."
      : "No design in the address (k=…, or gen=…&i=…): open one from the study's page.");
  }
  let study, pareto, design;
  try {
    [study, pareto, design] = await Promise.all([api.study(studyId), api.pareto(studyId), loadDesign(studyId, ref)]);
  } catch (e) {
    // the study itself is gone ("no study 9", "study 9 was deleted ..."): its page is no way back
    const missing = /^(?:no study (\d+)$|study (\d+) was deleted)/.exec(e.message);
    const studyMissing = e.status === 404 && missing !== null && Number(missing[1] ?? missing[2]) === studyId;
    return fail(`Could not load the design: ${e.message}.`, { studyMissing });
  }
  const designs = [design];
  const second = await comparedDesign();
  if (second?.design) designs.push(second.design);
  document.title = `mountopt · ${design.title} · ${study.name}`;
  $("#crumb-study").textContent = `study ${study.id}`;
  $("#crumb-study").href = `/study.html?id=${study.id}`;
  $("#title").textContent = designs.length > 1 ? `${designs[0].title} vs ${designs[1].title}` : design.title;
  setStatus($("#summary-line"), summaryLine(study, design));
  showSystemFile($("#system-file"), $("#system-file-note"), design);
  fillCompareMenu(pareto);
  $("#compare-page").href = compareUrl(studyId, designs.map((d) => d.ref));
  $("#compare-page").hidden = false;
  showValidity(designs);
  const constraint = deflectionConstraint(study.constraint_names);
  const notes = [];
  if (design.ref.k === undefined) {
    notes.push("This design is not on the final Pareto front: its statistics are the optimisation's "
      + "estimates of its generation; the cloud below is its Monte Carlo re-evaluation.");
  }
  if (second?.error) notes.push(`No comparison: could not load design ${q.get("vs")} (${second.error}).`);
  // a working point past the small-rotation or force-law range (models/evaluate.py warnings)
  for (const d of designs) {
    for (const w of d.evaluation?.warnings || []) notes.push(`${designs.length > 1 ? `${d.title}: ` : ""}Warning: ${w}.`);
  }
  $("#notice").hidden = !notes.length;
  $("#notice").textContent = notes.join(" ");
  $("#figures").replaceChildren(summaryTable(designs, pareto.objective_names, constraint));
  modalSection(designs);
  await drawLayout($("#layout3d"), designs[0], designs[1] || null);
  await drawLoadCases($("#loadcases"), designs[0], designs[1] || null, constraint);
  loadCaseNote(designs, constraint);
  await drawSweep($("#sweep"), designs);
  await drawCloud($("#cloud"), designs);
  await drawContributions($("#contrib-bars"), $("#contrib-polar"), designs);
  if (design.ref.k !== undefined) {  // final Pareto designs only (the API's)
    setupSensitivity(studyId, design.ref.k);
    setupWhatIf(studyId, design.ref.k);
  }
  window.__viewerTimings = { complete: performance.now() - t0 };
  window.__designs = designs;
  document.body.dataset.ready = "1";
}

main().catch((e) => {
  fail(`Could not show the design: ${e.message}.`);
  console.warn(e);
});
