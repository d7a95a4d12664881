// Key figures of one design, or of two side by side (the comparison). A number that is no
// result (a penalty, a statistic of too few samples, a figure of statics that did not
// converge) is shown as "— (why)", never as a value.
import { el } from "../dom.js";
import { fmt, objectiveInfo, variableInfo } from "../units.js";
import { constraintLabel, convergedMaxima, worstUtilisation } from "./load-cases.js";
import { FAILED, idleConverged, objectiveFailure, unconvergedCases } from "./validity.js";

const failed = (why) => `${FAILED} (${why})`;

function objectiveRows(d, objectiveNames) {
  const rows = [];
  objectiveNames.forEach((name, j) => {
    const info = objectiveInfo(name);
    const value = d.objectives ? d.objectives[name] : d.objectiveValues?.[j];
    const why = objectiveFailure(d, name, value);
    rows.push([`${info.label} (optimisation)`, why ? failed(why) : fmt(value * info.scale, 4), info.unit]);
    if (d.reevaluated) {
      const again = d.reevaluated[name];
      const whyAgain = objectiveFailure(d, name, again, false);
      rows.push([`${info.label} (re-evaluated)`, whyAgain ? failed(whyAgain) : fmt(again * info.scale, 4), info.unit]);
    }
  });
  return rows;
}

// Modes, TRA and responses are taken at the idle working point.
function dynamicRows(ev, idleOk) {
  const show = (text) => (idleOk ? text : failed("idle did not converge"));
  const rows = [["Bounce frequency", show(fmt(ev.modes.bounce_hz, 4)), "Hz"]];
  ev.modes.frequencies_hz.forEach((f, r) => rows.push([`Mode ${r + 1} (${ev.modes.dominant_dof[r]})`, show(f.toFixed(2)), "Hz"]));
  rows.push(["TRA decoupling index", show(fmt(ev.tra.index, 4)), "–"]);
  rows.push(["TRA angle to crank axis", show(ev.tra.angle_to_crank_deg.toFixed(2)), "°"]);
  rows.push(["Chassis KE, RMS over sweep", show(fmt(ev.response.chassis_ke_rms * 1e3, 4)), "mJ"]);
  for (const [p, v] of Object.entries(ev.response.points)) rows.push([`${p} z acceleration at idle`, show(v.accel_db.z.toFixed(2)), "dB re 1 m/s²"]);
  return rows;
}

function staticRows(d, constraint) {
  const ev = d.evaluation;
  const notConverged = unconvergedCases(d);
  const rows = [];
  if (notConverged.length) {
    const why = failed(`did not converge: ${notConverged.join(", ")}`);
    const max = convergedMaxima(d);
    rows.push(["Max mount deflection", why, "mm"]);
    rows.push(["Max mount deflection, converged load cases", Number.isFinite(max.deflection) ? (max.deflection * 1e3).toFixed(2) : FAILED, "mm"]);
  } else {
    rows.push(["Max mount deflection", (ev.max_mount_deflection_m * 1e3).toFixed(2), "mm"]);
  }
  if (constraint) {
    const share = (notConverged.length ? convergedMaxima(d).deflection : ev.max_mount_deflection_m) / constraint.max;
    rows.push(["Max mount deflection / study constraint", Number.isFinite(share) ? `${(100 * share).toFixed(0)} %` : FAILED, constraintLabel(constraint).replace("constraint: ", "")]);
  }
  const worst = worstUtilisation(d);
  rows.push(["Worst deflection / lmax (force-law knee)", Number.isFinite(worst.share) ? `${(100 * worst.share).toFixed(0)} %` : FAILED, worst.where]);
  if (notConverged.length) {
    const max = convergedMaxima(d);
    rows.push(["Max powertrain rotation", failed(`did not converge: ${notConverged.join(", ")}`), "°"]);
    rows.push(["Max powertrain rotation, converged load cases", Number.isFinite(max.rotation) ? max.rotation.toFixed(2) : FAILED, "°"]);
  } else {
    rows.push(["Max powertrain rotation", ev.max_rotation_deg.toFixed(2), "°"]);
  }
  return rows;
}

function rowsOf(d, objectiveNames, constraint) {
  const ev = d.evaluation;
  const rows = [["Feasible", d.feasible ? "yes" : "no"], ...objectiveRows(d, objectiveNames)];
  if (!ev) return rows.concat(variableRows(d));
  return rows.concat(dynamicRows(ev, idleConverged(d)), staticRows(d, constraint), variableRows(d));
}

function variableRows(d) {
  return Object.entries(d.x || {}).map(([path, v]) => { const info = variableInfo(path); return [info.label, fmt(v * info.scale, 4), info.unit]; });
}

export function summaryTable(designs, objectiveNames, constraint = null) {
  const all = designs.map((d) => rowsOf(d, objectiveNames, constraint));
  const head = el("tr", {}, el("th", { class: "text", scope: "col" }, "Quantity"),
    ...designs.map((d) => el("th", { scope: "col" }, d.title)), el("th", { class: "text", scope: "col" }, "Unit"));
  const byLabel = all.map((rows) => new Map(rows.map((row) => [row[0], row])));
  const labels = [...new Set(all.flat().map((row) => row[0]))];
  const body = labels.map((label) => {
    const cells = byLabel.map((m) => m.get(label));
    const differs = all.length > 1 && cells.some((c) => c?.[1] !== cells[0]?.[1]);
    const unit = cells.find((c) => c)?.[2] || "";
    return el("tr", { class: differs ? "differs" : "" }, el("td", { class: "text" }, label),
      ...cells.map((c) => el("td", { class: c?.[1]?.startsWith(FAILED) ? "failed" : "" }, c?.[1] ?? "–")), el("td", { class: "text" }, unit));
  });
  return el("table", { class: "data summary-table" }, el("thead", {}, head), el("tbody", {}, body));
}
