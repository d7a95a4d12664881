// Plotly charts whose legend and mode bar never cover data: the legend goes under the
// chart (container coordinates, below the x axes' tick labels and titles) and the chart
// grows by it; the top margin holds the mode bar. The room is measured after drawing (a
// legend's rows depend on its entries' widths), so it fits at any width.
import { PLOT_CONFIG, plotly } from "../dom.js";

const GAP_PX = 6;  // between the axes' labels and the legend, and under the mode bar
const drawn = new Set();  // the charts to measure again when the window's width changes
const plotHeight = new WeakMap();  // chart -> the height its layout leaves the plot areas (px)

// The layout with its legend under the chart, horizontal, from the chart's left edge (not
// the plot's: on a phone the left margin would cut long entries); never a scrolled box
// (Plotly's default caps a horizontal legend at half the chart's height).
export function legendBelow(layout) {
  return {
    ...layout,
    legend: { ...(layout.legend || {}), orientation: "h", x: 0, xanchor: "left", xref: "container", y: 0, yanchor: "bottom", yref: "container",
      bgcolor: "rgba(255,255,255,0)", maxheight: 2000 },
  };
}

// Plotly.react, then the margins grown or shrunk until the legend sits under the axes'
// labels and the mode bar above the plot area. Not dom.react: its fitLegend estimates the
// legend's rows on a phone and gives each entry the plot's width, which cut long entries.
export async function drawPlot(node, traces, layout, config = PLOT_CONFIG) {
  await plotly().react(node, traces, legendBelow(layout), config);
  const full = node._fullLayout;
  plotHeight.set(node, full.height - full.margin.t - full.margin.b);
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

// A few passes: the relayout may re-wrap the legend or move the labels Plotly pushes.
async function fitRoom(node) {
  for (let pass = 0; pass < 3; pass++) if (!(await fitOnce(node))) return;
}

// The margins the legend and the mode bar need, set absolutely (Plotly's own push for a
// legend ignores the axes' labels above it, and a margin takes the larger of the layout's
// and the pushes, so growing the layout's margin by a shortfall need not move anything);
// the chart's height is the plot areas' height of its layout plus these margins.
async function fitOnce(node) {
  const full = node._fullLayout;
  if (!full) return false;
  const { areas, legend, modebar } = chartBoxes(node);
  if (!areas.length) return false;
  const top = node.getBoundingClientRect().top;
  const size = full._size;  // the margins as drawn, pushes included
  let t = size.t, b = size.b;
  if (modebar && modebar.height > 0) t = Math.max(t, Math.ceil(modebar.bottom - top + GAP_PX));
  if (legend && legend.height > 0 && full.showlegend !== false) {
    const plotBottom = Math.max(...areas.map((a) => a.bottom));
    b = Math.ceil(labelsBottom(node) - plotBottom + legend.height + 2 * GAP_PX);
  }
  const height = Math.round(t + (plotHeight.get(node) ?? full.height - size.t - size.b) + b);
  if (Math.abs(t - size.t) < 1 && Math.abs(b - size.b) < 1 && Math.abs(height - full.height) < 1) return false;
  if (node.style.height) node.style.height = `${height}px`;  // a box sized in the page
  await plotly().relayout(node, { height, "margin.t": t, "margin.b": b });
  return true;
}

let resizeTimer = null;
window.addEventListener("resize", () => {
  clearTimeout(resizeTimer);
  resizeTimer = setTimeout(() => {
    for (const node of drawn) if (node.isConnected && node._fullLayout) fitRoom(node);
  }, 250);
});
