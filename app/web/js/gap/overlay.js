// The model-gap overlays as one interactive Plotly chart (hover, zoom): a channel's measured
// phasors (dots with ±2σ) against the model before (dashed red) and after the fix (blue),
// magnitude above and phase below on a shared engine-speed or frequency axis. The data are
// GET /api/gap/{id}/overlays (solver/gap/report.py overlay_phasors); names and units from
// js/units.js GAP_OVERLAY.
import { PLOT_CONFIG, baseLayout, plotly } from "../dom.js";
import { drawPlot } from "../charts/plot.js";
import { GAP_OVERLAY } from "../units.js";

const COLORS = { measured: "#222", before: "#d62728", after: "#1f77b4" };
const NAMES = { measured: "measured ±2σ", before: "model before", after: "model after the fix" };
const PHASE_BAR_MAX_DEG = 90;  // a wider ±2σ phase bar says nothing: the phase is noise there

// "powertrain acceleration at LHM along z", "mount force of LHM along w"
export function channelWords(ch) {
  if (ch.quantity === "mount_force") return `${GAP_OVERLAY.mount_force.label} of ${ch.mount} along ${ch.axis}`;
  const where = ch.location ? ` at ${ch.location}` : "";
  return `${ch.body ? `${ch.body} ` : ""}${GAP_OVERLAY.acceleration.label}${where}${ch.direction ? ` along ${ch.direction}` : ""}`;
}

export const quantityOf = (ch) => GAP_OVERLAY[ch.quantity] || { label: ch.quantity, unit: ch.unit, scale: 1 };
const axisTitle = (info) => `${info.label} [${info.unit}]`;

// Phases in (−180, 180]: a jump of more than 180° between neighbours is a wrap, not a
// change, and gets a gap instead of a line across the panel.
function unwrapGaps(x, phase) {
  const xs = [], ys = [];
  phase.forEach((p, i) => {
    if (i > 0 && Math.abs(p - phase[i - 1]) > 180) { xs.push(null); ys.push(null); }
    xs.push(x[i]); ys.push(p);
  });
  return [xs, ys];
}

// The traces and layout of one channel; against: "rpm" or "frequency_hz".
export function overlayFigure(data, index, against = "rpm") {
  const ch = data.channels[index];
  const q = quantityOf(ch), ph = GAP_OVERLAY.phase_deg, xInfo = GAP_OVERLAY[against];
  const x = data[against];
  const other = against === "rpm" ? data.frequency_hz : data.rpm;
  const otherInfo = against === "rpm" ? GAP_OVERLAY.frequency_hz : GAP_OVERLAY.rpm;
  const withPhase = !ch.magnitude_only && ch.measured.phase_deg !== null;
  const hoverX = `%{x:.4~g} ${xInfo.unit} (%{customdata:.4~g} ${otherInfo.unit})`;
  const traces = [];
  const scaled = (v) => v.map((m) => m * q.scale);
  traces.push({
    type: "scatter", mode: "markers", name: NAMES.measured, legendgroup: "measured", x, y: scaled(ch.measured.magnitude),
    customdata: other, marker: { color: COLORS.measured, size: 5 },
    error_y: { type: "data", array: scaled(ch.measured.noise.map((s) => 2 * s)), color: "#999", thickness: 1, width: 0 },
    hovertemplate: `${hoverX}<br>measured: %{y:.4~g} ${q.unit}<extra></extra>`,
  });
  for (const key of ["before", "after"]) {
    traces.push({
      type: "scatter", mode: "lines", name: NAMES[key], legendgroup: key, x, y: scaled(ch[key].magnitude), customdata: other,
      line: { color: COLORS[key], width: key === "after" ? 2 : 1.5, dash: key === "before" ? "dash" : "solid" },
      hovertemplate: `${hoverX}<br>${NAMES[key]}: %{y:.4~g} ${q.unit}<extra></extra>`,
    });
  }
  if (withPhase) {
    // the phase's 1σ from the noise of the real and imaginary parts: σ/|y| rad
    const bars = ch.measured.magnitude.map((m, i) => {
      const deg = (2 * ch.measured.noise[i] / Math.max(m, 1e-300)) * 180 / Math.PI;
      return deg <= PHASE_BAR_MAX_DEG ? deg : 0;
    });
    traces.push({
      type: "scatter", mode: "markers", name: `${NAMES.measured} phase`, legendgroup: "measured", showlegend: false,
      x, y: ch.measured.phase_deg, customdata: other, xaxis: "x", yaxis: "y2", marker: { color: COLORS.measured, size: 5 },
      error_y: { type: "data", array: bars, color: "#999", thickness: 1, width: 0 },
      hovertemplate: `${hoverX}<br>measured phase: %{y:.1f}${ph.unit}<extra></extra>`,
    });
    for (const key of ["before", "after"]) {
      const [xs, ys] = unwrapGaps(x, ch[key].phase_deg);
      const cd = unwrapGaps(other, ch[key].phase_deg)[0];
      traces.push({
        type: "scatter", mode: "lines", name: `${NAMES[key]} phase`, legendgroup: key, showlegend: false, x: xs, y: ys,
        customdata: cd, xaxis: "x", yaxis: "y2",
        line: { color: COLORS[key], width: key === "after" ? 2 : 1.5, dash: key === "before" ? "dash" : "solid" },
        hovertemplate: `${hoverX}<br>${NAMES[key]}: %{y:.1f}${ph.unit}<extra></extra>`,
      });
    }
  }
  const layout = baseLayout({
    height: withPhase ? 520 : 380,
    margin: { l: 70, r: 20, t: 40, b: 50 },
    hovermode: "x unified",
    xaxis: { title: { text: axisTitle(xInfo) }, anchor: withPhase ? "y2" : "y", zeroline: false },
    yaxis: { title: { text: `|${q.label}| [${q.unit}]` }, domain: withPhase ? [0.42, 1] : [0, 1], rangemode: "tozero", zeroline: false },
  });
  if (withPhase) {
    layout.yaxis2 = { title: { text: axisTitle(ph) }, domain: [0, 0.32], range: [-190, 190], tickvals: [-180, -90, 0, 90, 180], zeroline: false };
  }
  return { traces, layout };
}

// The menu's line of a channel: its name, in words, and its χ²/dof before → after.
export function channelOption(ch, fit) {
  const gap = fit ? ` (χ²/dof ${fit[0].toPrecision(3)} → ${fit[1].toPrecision(3)})` : "";  // as the gap table
  return `${ch.channel}: ${channelWords(ch)}${ch.magnitude_only ? ", magnitude only" : ""}${gap}`;
}

// No chart while another run's overlays load.
export function clearOverlay(node) {
  plotly().purge(node);
  delete node.dataset.channel;
}

export function drawOverlay(node, data, index, against) {
  const { traces, layout } = overlayFigure(data, index, against);
  node.dataset.channel = data.channels[index].channel;
  return drawPlot(node, traces, layout, { ...PLOT_CONFIG, scrollZoom: false });
}
