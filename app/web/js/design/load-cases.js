// Load-case deflections of every mount axis (mm): bars per load case, each axis's lmax as a
// black tick and the study's deflection constraint, if it has one, as a red dashed line.
// lmax is the knee of the force law (where the mount reaches fmax), not a limit: the
// limit a design must keep is the study's max_mount_deflection constraint. Rods: the axial
// component only. A load case whose statics did not converge is hatched grey: its numbers
// are the last Newton iterate, not a working point, and the axis range ignores them.
import { NARROW_PX, PLOT_CONFIG, baseLayout } from "../dom.js";
import { drawPlot } from "../charts/plot.js";
import { unconvergedCases } from "./validity.js";

export const LMAX_NAME = "lmax (force-law knee)";

export function deflectionRows(detail) {
  const lc = detail.evaluation.load_cases;
  const mounts = detail.geometry.mounts;
  const cats = [];
  for (const m of mounts) {
    const axes = m.kind === "rod" ? ["axial"] : ["u", "v", "w"];
    axes.forEach((a, j) => cats.push({ mount: m.name, axis: j, label: `${m.name} ${a}`, lmax: m.lmax[j] }));
  }
  const failed = new Set(unconvergedCases(detail));
  const cases = Object.keys(lc).filter((c) => !failed.has(c));
  return { cats, cases, failed: [...failed], value: (c, cat) => Math.abs(lc[c].mount_deflection_m[cat.mount]?.[cat.axis] ?? NaN) };
}

// The study's constraint on max_mount_deflection ("max_mount_deflection.mean<=0.012"): {stat, max} in m.
export function deflectionConstraint(constraintNames = []) {
  for (const name of constraintNames) {
    const m = /^max_mount_deflection\.(mean|std)<=(.+)$/.exec(name);
    if (m && Number.isFinite(Number(m[2]))) return { stat: m[1], max: Number(m[2]) };
  }
  return null;
}

export const constraintLabel = (c) => `constraint: max deflection ${c.stat === "std" ? "STDV" : "MEAN"} ≤ ${(c.max * 1e3).toFixed(1)} mm`;

// The largest |deflection| and powertrain rotation over the converged load cases (m, °).
export function convergedMaxima(detail) {
  const { cats, cases, value } = deflectionRows(detail);
  const lc = detail.evaluation.load_cases;
  let deflection = cases.length ? 0 : NaN, rotation = cases.length ? 0 : NaN;
  for (const c of cases) {
    for (const cat of cats) deflection = Math.max(deflection, value(c, cat));
    for (const r of lc[c].rotation_rad) rotation = Math.max(rotation, (Math.abs(r) * 180) / Math.PI);
  }
  return { deflection, rotation };
}

export function drawLoadCases(node, detail, other = null, constraint = null) {
  const { cats, cases, failed, value } = deflectionRows(detail);
  // On a phone 8 axes share ~250 px: a label on two lines ("LHM<br>u") instead of one at 30°.
  const narrow = (node.clientWidth || window.innerWidth) < NARROW_PX;
  const catLabel = (c) => (narrow ? c.label.replace(" ", "<br>") : c.label);
  const x = cats.map(catLabel);
  const traces = cases.map((c) => ({ type: "bar", name: c, x, y: cats.map((cat) => value(c, cat) * 1e3),
    hovertemplate: `${c}<br>%{x}: %{y:.2f} mm<extra></extra>` }));
  for (const c of failed) {
    traces.push({ type: "bar", name: `${c} (did not converge)`, x, y: cats.map((cat) => value(c, cat) * 1e3),
      marker: { color: "#d0d3d8", line: { color: "#6b7280", width: 1 }, pattern: { shape: "/", fgcolor: "#6b7280", size: 6 } },
      hovertemplate: `${c}: statics did not converge<br>%{x}: last Newton iterate %{y:.2f} mm (no working point)<extra></extra>` });
  }
  // lmax as a line across its bar group (0.8 of a category with Plotly's bargap 0.2), in data
  // units so it never outgrows the group; a legend-only trace names it, hidden markers hover it.
  const lmaxLine = { color: "#111", width: 3 };
  const shapes = cats.map((c, i) => ({ type: "line", xref: "x", yref: "y", x0: i - 0.4, x1: i + 0.4,
    y0: c.lmax * 1e3, y1: c.lmax * 1e3, line: lmaxLine }));
  traces.push({ type: "scatter", mode: "lines", name: LMAX_NAME, legendgroup: "lmax", x: [null], y: [null], line: lmaxLine });
  traces.push({ type: "scatter", mode: "markers", name: LMAX_NAME, legendgroup: "lmax", showlegend: false, x,
    y: cats.map((c) => c.lmax * 1e3), marker: { size: 12, opacity: 0 },
    hovertemplate: "lmax %{x}: %{y:.2f} mm, where the force law reaches fmax (not a limit)<extra></extra>" });
  const top = [];
  for (const c of cases) for (const cat of cats) top.push(value(c, cat), cat.lmax);
  if (constraint && constraint.stat === "mean") {
    // A line across every axis: the study requires the MEAN of the largest deflection below it.
    const name = narrow ? `constraint ≤ ${(constraint.max * 1e3).toFixed(1)} mm` : constraintLabel(constraint);
    traces.push({ type: "scatter", mode: "lines", name, x: [x[0], x[x.length - 1]],
      y: [constraint.max * 1e3, constraint.max * 1e3], line: { color: "#b3261e", width: 2, dash: "dash" },
      hovertemplate: `${constraintLabel(constraint)} (the study's constraint)<extra></extra>` });
    top.push(constraint.max);
  }
  if (other) {
    const o = deflectionRows(other);
    const y = o.cats.map((cat) => (o.cases.length ? Math.max(...o.cases.map((c) => o.value(c, cat))) * 1e3 : NaN));
    traces.push({ type: "scatter", mode: "markers", name: `max over converged cases, ${other.title}`, x: o.cats.map(catLabel),
      y, marker: { symbol: "x", size: 9, color: "#d7263d" } });
    top.push(...y.map((v) => v / 1e3));
  }
  const finiteTop = top.filter(Number.isFinite);
  // Without converged cases the range is Plotly's own; with them, unconverged bars are cut off.
  const range = finiteTop.length ? [0, 1.12 * Math.max(...finiteTop) * 1e3] : undefined;
  const layout = baseLayout({ barmode: "group", height: 360, shapes,
    xaxis: narrow ? { tickangle: 0 } : {},
    yaxis: { title: { text: "|deflection| [mm]" }, rangemode: "tozero", ...(range && failed.length ? { range } : {}) },
    margin: { l: 60, r: 10, t: 40, b: 60 } });
  return drawPlot(node, traces, layout, PLOT_CONFIG);
}

// The worst converged case per mount axis as a share of lmax (the force-law knee).
export function worstUtilisation(detail) {
  const { cats, cases, value } = deflectionRows(detail);
  let worst = { share: NaN, where: "no converged load case" };
  for (const cat of cats) for (const c of cases) {
    const share = value(c, cat) / cat.lmax;
    if (Number.isFinite(share) && !(share <= worst.share)) worst = { share, where: `${cat.label}, ${c}` };
  }
  return worst;
}
