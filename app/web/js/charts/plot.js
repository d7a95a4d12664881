// Plotly charts whose legend and mode bar never cover data: the legend goes under the
// chart (container coordinates, below the x axes' tick labels and titles) and the chart
// grows by it; the top margin holds the mode bar. The room is measured after drawing (a
// legend's rows depend on its entries' widths), so it fits at any width.
import { PLOT_CONFIG, plotly, react } from "../dom.js";

const GAP_PX = 6;  // between the axes' labels and the legend, and under the mode bar
const drawn = new Set();  // the charts to measure again when the window's width changes

// The layout with its legend under the chart, left-aligned and horizontal; never a
// scrolled box (Plotly's default caps a horizontal legend at half the chart's height).
export function legendBelow(layout) {
  return {
    ...layout,
    legend: { ...(layout.legend || {}), orientation: "h", x: 0, xanchor: "left", y: 0, yanchor: "bottom", yref: "container",
      bgcolor: "rgba(255,255,255,0)", maxheight: 2000 },
  };
}

// Plotly.react (dom.react: on a phone the legend is placed by fitLegend first), then the
// margins grown or shrunk until the legend sits under the axes' labels and the mode bar
// above the plot area.
export async function drawPlot(node, traces, layout, config = PLOT_CONFIG) {
  await react(node, traces, legendBelow(layout), config);
  await fitRoom(node);
  drawn.add(node);
  return node;
}

// Bounding boxes of a drawn chart (page pixels): the plot areas (every cartesian subplot's
// drag rectangle, a polar chart's background), the legend and the mode bar. Tests read them.
export function chartBoxes(node) {
  const box = (e) => e.getBoundingClientRect();
  const areas = [...node.querySelectorAll(".nsewdrag, .polarlayer .plotbg path")].map(box).filter((b) => b.width > 0 && b.height > 0);
  const legend = node.querySelector(".legend");
  const modebar = node.querySelector(".modebar");
  return { areas, legend: legend ? box(legend) : null, modebar: modebar ? box(modebar) : null };
}

// The lowest point of what is drawn under the plot areas other than the legend: the x
// axes' tick labels and titles, a polar chart's angular labels.
function labelsBottom(node) {
  let bottom = -Infinity;
  for (const e of node.querySelectorAll(".xaxislayer-above text, .infolayer [class^='g-x'] text, .polarlayer .angular-axis text, .nsewdrag, .polarlayer .plotbg path")) {
    const b = e.getBoundingClientRect();
    if (b.height > 0) bottom = Math.max(bottom, b.bottom);
  }
  return bottom;
}

// A few passes: a margin that Plotly's automargin already pushed further takes a second one.
async function fitRoom(node) {
  for (let pass = 0; pass < 3; pass++) if (!(await fitOnce(node))) return;
}

async function fitOnce(node) {
  const full = node._fullLayout;
  if (!full) return false;
  const { areas, legend, modebar } = chartBoxes(node);
  if (!areas.length) return false;
  const margin = { ...full.margin };
  let grow = 0;
  const plotTop = Math.min(...areas.map((a) => a.top));
  if (modebar && modebar.height > 0) {
    const lack = modebar.bottom + GAP_PX - plotTop;
    if (lack > 0) { margin.t += lack; grow += lack; }
  }
  if (legend && full.showlegend !== false) {
    // the legend is anchored at the chart's bottom: more bottom margin moves it down by as much
    const lack = labelsBottom(node) + GAP_PX - legend.top;
    if (lack > 0.5 || lack < -2 * GAP_PX) { margin.b += lack; grow += lack; }
  }
  if (Math.abs(grow) < 0.5) return false;
  const height = full.height + grow;
  if (node.style.height) node.style.height = `${height}px`;  // a box sized in the page
  await plotly().relayout(node, { height, margin: { ...margin, autoexpand: true } });
  return true;
}

let resizeTimer = null;
window.addEventListener("resize", () => {
  clearTimeout(resizeTimer);
  resizeTimer = setTimeout(() => {
    for (const node of drawn) if (node.isConnected && node._fullLayout) fitRoom(node);
  }, 250);
});
