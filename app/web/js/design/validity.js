// Which numbers of a design are results and which are not. A design whose samples all
// failed has penalty objectives (1e30, solver/robust.py), a load case whose Newton
// iteration did not converge has no working point, and a Monte Carlo sample whose statics
// failed is no sample of the design: the page shows these as failed, never as values.
import { PENALTY } from "../study-data.js";
import { parseObjective } from "../units.js";

export const FAILED = "—";

// The optimisation's samples of the design ({valid, total}), when the API says.
export function sampleCounts(d) {
  const s = d.samples;
  return s && Number.isFinite(s.valid) && Number.isFinite(s.total) ? s : null;
}

// Why an objective's value is no result ("" when it is one). `counted`: the value is the
// optimisation's estimate, whose sample counts are known; re-estimates have only the penalty.
export function objectiveFailure(d, name, value, counted = true) {
  const s = counted ? sampleCounts(d) : null;
  if (s && s.valid === 0) return "no valid sample";
  // MEAN and STDV with ddof = 1: one sample has a mean but no standard deviation.
  if (s && s.valid === 1 && parseObjective(name).stat === "std") return "one valid sample";
  if (value === null || value === undefined || !Number.isFinite(value) || Math.abs(value) >= PENALTY) return "failed";
  return "";
}

export function unconvergedCases(d) {
  const lc = d.evaluation?.load_cases || {};
  return Object.keys(lc).filter((c) => lc[c].converged === false);
}

// Older stored details have no `statics`: then only the load cases say.
export const idleConverged = (d) => d.statics?.idle_converged !== false;

// Per Monte Carlo sample: did its statics converge (all, when the API does not say).
export function cloudConverged(d) {
  const v = d.cloud?.values;
  const n = d.cloud?.samples ?? 0;
  const flags = Array.isArray(v?.converged) ? v.converged.map((c) => c !== false) : new Array(n).fill(true);
  return { flags, valid: flags.filter(Boolean).length, total: flags.length };
}

const list = (names) => names.join(", ");

// The banner lines of one design, worst first; empty when every number is a result.
export function validityNotes(d) {
  const notes = [];
  const s = sampleCounts(d);
  if (s && s.valid === 0) {
    notes.push({ kind: "failed", text: `No valid sample: the statics did not converge in any sample (0 of ${s.total}). `
      + "The optimisation's MEAN and STDV of this design are penalty values and are shown as “—”." });
  } else if (s && s.valid < s.total) {
    notes.push({ kind: "partial", text: `${s.valid} of ${s.total} samples valid: the optimisation's MEAN and STDV are over the valid samples only`
      + (s.valid === 1 ? "; one valid sample has no STDV (“— (one valid sample)”)." : ".") });
  }
  if (!idleConverged(d)) {
    notes.push({ kind: "failed", text: "The nominal idle working point did not converge: its modes, TRA and responses are no results (“—”)." });
  }
  const cases = unconvergedCases(d);
  if (cases.length) {
    notes.push({ kind: "partial", text: `Nominal statics did not converge in load case${cases.length > 1 ? "s" : ""} ${list(cases)}: `
      + "hatched grey in the deflection chart (the last Newton iterate, not a working point) and left out of the maximum deflection and rotation." });
  }
  const cloud = cloudConverged(d);
  if (cloud.total && cloud.valid < cloud.total) {
    notes.push({ kind: cloud.valid ? "partial" : "failed", text: `Monte Carlo cloud: ${cloud.valid} of ${cloud.total} samples converged; the others are hidden (grey crosses in its legend).` });
  }
  return notes;
}
