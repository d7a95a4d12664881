// Small DOM helpers (no framework).

export const $ = (sel, root = document) => root.querySelector(sel);

export function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === undefined || v === null || v === false) continue;
    if (k === "class") node.className = v;
    else if (k === "text") node.textContent = v;
    else if (k.startsWith("on") && typeof v === "function") node.addEventListener(k.slice(2), v);
    else if (k === "dataset") Object.assign(node.dataset, v);
    else node.setAttribute(k, v === true ? "" : v);
  }
  for (const c of children.flat()) {
    if (c === null || c === undefined || c === false) continue;
    node.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return node;
}

export function setStatus(node, text, kind = "") {
  node.textContent = text;
  node.className = `status-line ${kind}`;
}

// Select [from, to) in a textarea and scroll it there: focus() alone does not scroll to a
// selection made before it, so the field stayed out of sight in a long document.
export function selectInTextarea(textarea, from, to) {
  textarea.focus();
  textarea.setSelectionRange(from, to);
  const line = textarea.value.slice(0, from).split("\n").length - 1;
  const style = getComputedStyle(textarea);
  const lineHeight = parseFloat(style.lineHeight) || 1.2 * parseFloat(style.fontSize);
  textarea.scrollTop = Math.max(0, line * lineHeight - textarea.clientHeight / 3);
}

export function params() {
  return new URLSearchParams(window.location.search);
}

// Plotly is loaded by a classic <script> from /vendor/plotly.min.js.
export function plotly() {
  if (!window.Plotly) throw new Error("Plotly.js did not load from /vendor/plotly.min.js");
  return window.Plotly;
}

// The Plotly trace type for a chart of n markers: WebGL from WEBGL_FROM on, so that 10,000+
// stay fast; SVG below, which draws a few hundred points before a WebGL context has even
// started (0.85–1.4 s with software rendering, as in the headless tests; docs/viewer.md).
export const WEBGL_FROM = 2000;
export const markerType = (n) => (n >= WEBGL_FROM ? "scattergl" : "scatter");

export const PLOT_CONFIG = { responsive: true, displaylogo: false, modeBarButtonsToRemove: ["lasso2d", "select2d"] };

// Narrower than this (a phone), a legend beside or over a chart left a sliver of plot (a
// 9-entry legend over 80 px of bars): there it goes under the chart, which grows by it.
export const NARROW_PX = 600;
const LEGEND_ROW_PX = 24;
const GROUP_GAP_PX = 10;  // Plotly's tracegroupgap

export function fitLegend(node, traces, layout) {
  const width = node.clientWidth || window.innerWidth;
  if (width >= NARROW_PX || layout.showlegend === false) return layout;
  const shown = traces.filter((t) => t.showlegend !== false && t.name);
  if (shown.length < 2 && layout.showlegend !== true) return layout;  // Plotly shows no legend for one trace
  const perRow = width < 420 ? 1 : 2;  // a phone: one entry a row; half a desktop page: two
  const groups = new Set(shown.map((t) => t.legendgroup ?? "")).size;
  const rows = groups > 1 ? shown.length : Math.ceil(shown.length / perRow);  // groups start new rows
  const legendPx = LEGEND_ROW_PX * rows + GROUP_GAP_PX * (groups - 1) + 10;
  // the legend sits under the axis labels: the bottom margin grows by it (Plotly's own push
  // for a legend outside the plot shares that space with rotated tick labels)
  const margin = { ...(layout.margin || {}) };
  margin.b = (margin.b ?? 50) + legendPx;
  return {
    ...layout,
    height: (layout.height || node.clientHeight || 450) + legendPx,
    margin,
    // horizontal (a vertical one at the left widens the left margin), perRow entries a row
    legend: { ...(layout.legend || {}), orientation: "h", entrywidthmode: "fraction", entrywidth: 1 / perRow,
              x: 0, xanchor: "left", y: 0, yanchor: "bottom", yref: "container", bgcolor: "rgba(255,255,255,0)" },
  };
}

// How many panels of a subplot grid fit side by side in ``node``: ``wide`` on a desktop,
// two on half of one, one on a phone (panel titles and axis titles overlapped there).
export function gridColumns(node, wide) {
  const width = node.clientWidth || window.innerWidth;
  return Math.min(wide, width < 420 ? 1 : width < NARROW_PX ? 2 : wide);
}

// Plotly.react with the legend fitted to the screen (fitLegend).
export function react(node, traces, layout, config = PLOT_CONFIG) {
  const fitted = fitLegend(node, traces, layout);
  if (node.style.height && fitted.height) node.style.height = `${fitted.height}px`;  // a box sized in the page
  return plotly().react(node, traces, fitted, config);
}

export function baseLayout(extra = {}) {
  return {
    margin: { l: 60, r: 20, t: 30, b: 50 },
    font: { family: "system-ui, sans-serif", size: 12 },
    paper_bgcolor: "#fff",
    plot_bgcolor: "#fff",
    hovermode: "closest",
    ...extra,
  };
}
