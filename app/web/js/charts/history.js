// Iteration history (the paper's iteration-history figures): per generation, each
// objective's best and median, the normalised hypervolume and the feasible share.
import { PLOT_CONFIG, baseLayout, gridColumns } from "../dom.js";
import { drawPlot } from "./plot.js";

const TITLE_FONT = { family: "system-ui, sans-serif", size: 11 };  // baseLayout's family
const XGAP = 0.12;  // between panels, a share of a panel's width
const TITLE_ROOM_PX = 10;  // a title leaves this much of its panel's width to the y axis's automargin

// The width (px) of a panel title in its font.
function titlePx(text) {
  const ctx = document.createElement("canvas").getContext("2d");
  ctx.font = `${TITLE_FONT.size}px ${TITLE_FONT.family}`;
  return ctx.measureText(text).width;
}

export function drawHistory(node, history) {
  const panels = history.objectives.length + 2;
  const margin = { l: 55, r: 10, t: 70, b: 40 };
  // a panel's width (px): the plot's width shared by the columns and the gaps between them
  const panelPx = (n) => ((node.clientWidth || window.innerWidth) - margin.l - margin.r) / (n + XGAP * (n - 1)) - TITLE_ROOM_PX;
  // each objective's panel is titled by its display name with the unit ("Chassis kinetic
  // energy (RMS over sweep) MEAN [mJ]", units.js): four panels a row on a desktop, three
  // where one of those names would not fit; a phone's and half a desktop's narrow panels
  // take the short display names ("chassis KE MEAN [mJ]") where they do not fit
  const widest = Math.max(0, ...history.objectives.map((o) => titlePx(o.info.title)));
  let cols = gridColumns(node, 4);
  while (cols > 3 && panelPx(cols) < widest) cols--;
  const titlePanelPx = panelPx(cols);
  const objectiveTitle = (info) => (titlePx(info.title) <= titlePanelPx ? info.title : info.short);
  const rows = Math.ceil(panels / cols);
  const gen = history.generation;
  const traces = [];
  const layout = baseLayout({
    grid: { rows, columns: cols, pattern: "independent", xgap: XGAP, ygap: 0.38 },
    // the legend under the grid (charts/plot.js); the top margin holds the mode bar and the
    // top row's panel titles, which sit 14 % of a panel's height above it
    height: 230 * rows + 40, showlegend: true,
    margin, annotations: [],
  });
  const axisName = (p) => (p === 0 ? "" : String(p + 1));
  const title = (p, text) => {
    layout[`xaxis${axisName(p)}`] = { title: { text: "generation", standoff: 2 }, dtick: gen.length > 12 ? undefined : 1, automargin: true };
    layout[`yaxis${axisName(p)}`] = { automargin: true };
    layout.annotations.push({ text, showarrow: false, xref: `x${axisName(p)} domain`, yref: `y${axisName(p)} domain`,
      x: 0, y: 1.14, xanchor: "left", font: { size: TITLE_FONT.size } });
  };
  history.objectives.forEach((o, p) => {
    const s = o.info.scale;
    const ax = { xaxis: `x${axisName(p)}`, yaxis: `y${axisName(p)}` };
    traces.push({ ...ax, type: "scatter", mode: "lines+markers", name: "best", legendgroup: "best", showlegend: p === 0,
      x: gen, y: o.best.map((v) => (v === null ? null : v * s)), line: { color: "#1f5fbf" } });
    traces.push({ ...ax, type: "scatter", mode: "lines+markers", name: "median", legendgroup: "median", showlegend: p === 0,
      x: gen, y: o.median.map((v) => (v === null ? null : v * s)), line: { color: "#9aa5b8", dash: "dot" } });
    title(p, objectiveTitle(o.info));
  });
  const hv = history.objectives.length;
  traces.push({ xaxis: `x${axisName(hv)}`, yaxis: `y${axisName(hv)}`, type: "scatter", mode: "lines+markers", name: "hypervolume",
    x: gen, y: history.hypervolume, line: { color: "#1b7f3b" } });
  title(hv, "Hypervolume (normalised)");
  traces.push({ xaxis: `x${axisName(hv + 1)}`, yaxis: `y${axisName(hv + 1)}`, type: "scatter", mode: "lines+markers", name: "feasible share",
    x: gen, y: history.feasibleShare.map((v) => (v === null ? null : 100 * v)), line: { color: "#9a6700" } });
  title(hv + 1, "Feasible share [%]");
  layout[`yaxis${axisName(hv + 1)}`].range = [0, 105];
  return drawPlot(node, traces, layout, PLOT_CONFIG);
}
