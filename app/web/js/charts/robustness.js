// MEAN against STDV for each index with both statistics (the paper's Figure 7). A ring in
// each chart marks the Pareto design hovered in the table (highlightRobustness).
import { NARROW_PX, gridColumns, markerType, PLOT_CONFIG, baseLayout, plotly } from "../dom.js";
import { drawPlot } from "./plot.js";
import { fKey } from "../study-data.js";
import { highlightTrace } from "./pareto-scatter.js";

export function robustPairs(objectives) {
  const pairs = [];
  for (const m of objectives.filter((o) => o.stat === "mean")) {
    const s = objectives.find((o) => o.stat === "std" && o.name === m.name.replace(/\.mean$/, ".std"));
    if (s) pairs.push([m, s]);
  }
  return pairs;
}

export function drawRobustness(node, data, rows, paretoRows) {
  const pairs = robustPairs(data.objectives);
  if (!pairs.length) {
    node.textContent = "The study has no index with both MEAN and STDV objectives.";
    return Promise.resolve();
  }
  const traces = [];
  const cols = gridColumns(node, pairs.length);
  const gridRows = Math.ceil(pairs.length / cols);
  // A full label ("Chassis kinetic energy (RMS over sweep) MEAN [mJ]", ~370 px) is cut on a
  // phone's 320 px chart: narrow charts are titled with the metrics' short names (units.js).
  const narrow = (node.clientWidth || window.innerWidth) < NARROW_PX;
  const layout = baseLayout({ grid: { rows: gridRows, columns: cols, pattern: "independent", xgap: 0.1, ygap: 0.3 },
    height: 300 * gridRows + 40,
    margin: { l: 60, r: 10, t: 40, b: 55 } });
  const rings = [];
  const feasible = rows.filter((i) => data.cols.feasible[i]);
  const type = markerType(feasible.length + paretoRows.length);
  pairs.forEach(([m, s], p) => {
    const ax = p === 0 ? "" : String(p + 1);
    const unit = m.unit && m.unit !== "–" ? ` [${m.unit}]` : "";
    const pick = (cols, idx, o) => { const c = cols[fKey(o.name)]; return idx.map((i) => c[i] * o.scale); };
    traces.push({ type, mode: "markers", name: "Feasible designs", legendgroup: "f", showlegend: p === 0,
      xaxis: `x${ax}`, yaxis: `y${ax}`, x: pick(data.cols, feasible, m), y: pick(data.cols, feasible, s),
      marker: { size: 4, color: "rgba(31,95,191,0.4)" } });
    traces.push({ type, mode: "markers", name: "Pareto designs", legendgroup: "p", showlegend: p === 0,
      xaxis: `x${ax}`, yaxis: `y${ax}`, x: pick(data.paretoCols, paretoRows, m), y: pick(data.paretoCols, paretoRows, s),
      text: paretoRows.map((r) => `Pareto design ${data.paretoCols.k[r]}`),
      marker: { size: 9, symbol: "diamond", color: "#d7263d" } });
    rings.push({ index: traces.length, m, s });
    traces.push(highlightTrace({ xaxis: `x${ax}`, yaxis: `y${ax}`, marker: { size: 20, symbol: "circle-open", color: "#111", line: { width: 3 } } }));
    const shortUnit = /\s\[[^\]]*\]$/.exec(s.short)?.[0] ?? "";
    const xTitle = narrow ? m.short : `${m.label.replace(/ MEAN$/, "")} MEAN${unit}`;
    layout[`xaxis${ax}`] = { title: { text: xTitle }, zeroline: false };
    layout[`yaxis${ax}`] = { title: { text: `STDV${narrow ? shortUnit : unit}` }, zeroline: false };
  });
  node.rings = { rings, data };
  const done = drawPlot(node, traces, layout, PLOT_CONFIG);
  return node.highlighted == null ? done : done.then(() => highlightRobustness(node, node.highlighted));
}

// Ring Pareto design k (null: none) in every MEAN/STDV chart: one restyle of the rings.
export function highlightRobustness(node, k) {
  node.highlighted = k;
  if (!node.rings || !node.data) return;
  const { rings, data } = node.rings;
  const r = k == null ? -1 : Array.prototype.indexOf.call(data.paretoCols.k, k);
  const at = (o) => (r < 0 ? [] : [data.paretoCols[fKey(o.name)][r] * o.scale]);
  return plotly().restyle(node, { x: rings.map(({ m }) => at(m)), y: rings.map(({ s }) => at(s)) }, rings.map(({ index }) => index));
}
