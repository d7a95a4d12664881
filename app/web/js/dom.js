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
