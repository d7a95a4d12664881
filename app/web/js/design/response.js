// Responses: chassis kinetic energy over the sweep, the Monte Carlo cloud of the seat-floor
// accelerations (LHSF_Z against RHSF_Z, the paper's Figures 13–14) and the bounce/roll/pitch
// contributions to the seat-floor acceleration at idle (the paper's Figures 8 and 11).
import { markerType, PLOT_CONFIG, baseLayout } from "../dom.js";
import { designColor } from "../charts/palette.js";
import { drawPlot } from "../charts/plot.js";
import { objectiveInfo, withUnit } from "../units.js";
import { cloudConverged, idleConverged } from "./validity.js";

// A seat-floor channel of the cloud ("LHSF_Z") by the name the menus and tables give it
// ("Acceleration LHSF_Z", dB re 1 m/s²).
export function channelInfo(channel) {
  const [point, axis] = channel.split("_");
  return objectiveInfo(`point_accel_db[${point}.${axis.toLowerCase()}]`);
}

export function drawSweep(node, designs) {
  const traces = designs.map((d, n) => {
    const s = d.evaluation.response.sweep;
    return { type: "scatter", mode: "lines", name: d.title, x: s.rpm, y: s.chassis_ke.map((v) => v * 1e3), line: { color: designColor(n), width: 2 },
      customdata: s.rpm.map((r) => (2 * r) / 60), hovertemplate: "%{x:.0f} rpm (order 2: %{customdata:.1f} Hz)<br>%{y:.3g} mJ<extra></extra>" };
  });
  const layout = baseLayout({ height: 320, xaxis: { title: { text: "Engine speed [rpm] (order 2 excitation)" } },
    yaxis: { title: { text: "Chassis kinetic energy [mJ]" }, type: "log", dtick: 1, exponentformat: "power" } });
  return drawPlot(node, traces, layout, PLOT_CONFIG);
}

// Only samples whose statics converged are samples of the design: the others (last Newton
// iterate) are kept as hidden grey crosses, to be shown from the legend, and the counts
// are in the legend labels.
export function cloudTraceName(d) {
  const { valid, total } = cloudConverged(d);
  return valid === total ? `${d.title}: ${total} samples` : `${d.title}: ${valid} of ${total} samples converged`;
}

export function drawCloud(node, designs, xName = "LHSF_Z", yName = "RHSF_Z") {
  const traces = [];
  const cx = channelInfo(xName), cy = channelInfo(yName);
  const type = markerType(designs.reduce((n, d) => n + (d.cloud?.values?.[xName]?.length ?? 0), 0));
  designs.forEach((d, n) => {
    const v = d.cloud?.values;
    if (!v?.[xName] || !v?.[yName]) return;
    const { flags, valid, total } = cloudConverged(d);
    const pick = (values, ok) => values.filter((_, i) => flags[i] === ok);
    traces.push({ type, mode: "markers", name: cloudTraceName(d), legendgroup: d.title, x: pick(v[xName], true), y: pick(v[yName], true),
      marker: { size: 5, color: designColor(n), opacity: 0.5 },
      hovertemplate: `${d.title}<br>${cx.label} %{x:.2f} dB<br>${cy.label} %{y:.2f} dB<extra></extra>` });
    if (valid < total) {
      // Plotly leaves an empty trace out of the legend: with no converged sample this label carries the count.
      traces.push({ type, mode: "markers", name: `${d.title}: ${total - valid} of ${total} not converged (no result)`, visible: "legendonly",
        x: pick(v[xName], false), y: pick(v[yName], false), marker: { size: 6, symbol: "x", color: "#9aa0a6", opacity: 0.6 },
        hovertemplate: "statics did not converge: not a sample of the design<extra></extra>" });
    }
    const pts = d.evaluation.response.points;
    const [px, pa] = xName.split("_"), [qy, qa] = yName.split("_");
    const nx = pts[px]?.accel_db?.[pa.toLowerCase()], ny = pts[qy]?.accel_db?.[qa.toLowerCase()];
    if (Number.isFinite(nx) && Number.isFinite(ny) && idleConverged(d)) {
      // beside more than one other design, a star per design in the legend is clutter: it
      // follows its cloud's entry (one entry per design)
      traces.push({ type: "scatter", mode: "markers", name: `${d.title}: nominal`, x: [nx], y: [ny],
        legendgroup: d.title, showlegend: designs.length <= 2,
        marker: { size: 13, symbol: "star", color: designColor(n), line: { width: 1.5, color: "#111" } },
        hovertemplate: `${d.title}, nominal<br>${cx.label} %{x:.2f} dB<br>${cy.label} %{y:.2f} dB<extra></extra>` });
    }
  });
  if (!traces.length) {
    node.replaceChildren(document.createTextNode("No Monte Carlo cloud: the API re-evaluates the final Pareto designs only."));
    return Promise.resolve();
  }
  const layout = baseLayout({ height: 360, xaxis: { title: { text: withUnit(cx) } }, yaxis: { title: { text: withUnit(cy) }, scaleanchor: "x" } });
  return drawPlot(node, traces, layout, PLOT_CONFIG);
}

const PARTS = ["bounce", "roll", "pitch", "total"];
const PART_COLORS = { bounce: "#1f5fbf", roll: "#1b7f3b", pitch: "#c05600", total: "#1d2330" };

// Bars of |a| per point and part, and the phasors of one point as arrows from the origin.
export function drawContributions(barNode, polarNode, designs) {
  const withData = designs.filter((d) => d.seat_contributions);
  if (!withData.length) {
    for (const node of [barNode, polarNode]) node.replaceChildren(document.createTextNode("Contributions are computed for the final Pareto designs only."));
    return Promise.resolve();
  }
  const bars = [];
  withData.forEach((d, n) => {
    const sc = d.seat_contributions;
    const points = Object.keys(sc);
    for (const part of PARTS) {
      bars.push({ type: "bar", name: withData.length > 1 ? `${part} · ${d.title}` : part, legendgroup: part,
        x: points.map((p) => (withData.length > 1 ? `${p} · #${d.ref.k ?? n}` : p)),
        y: points.map((p) => Math.hypot(...sc[p][part])), marker: { color: PART_COLORS[part], opacity: n ? 0.55 : 1 },
        hovertemplate: `${part} %{x}: %{y:.3g} m/s²<extra></extra>` });
    }
  });
  const barLayout = baseLayout({ barmode: "group", height: 320, yaxis: { title: { text: "|vertical acceleration| at idle [m/s²]" } },
    });
  const first = withData[0].seat_contributions;
  const polar = [];
  for (const point of Object.keys(first)) {
    for (const part of PARTS) {
      const [re, im] = first[point][part];
      const r = Math.hypot(re, im), theta = (Math.atan2(im, re) * 180) / Math.PI;
      polar.push({ type: "scatterpolar", mode: "lines+markers", name: `${point} ${part}`, legendgroup: point,
        r: [0, r], theta: [theta, theta], line: { color: PART_COLORS[part], width: part === "total" ? 4 : 2, dash: point === Object.keys(first)[0] ? "solid" : "dot" },
        marker: { size: [0, 8] }, hovertemplate: `${point} ${part}: %{r:.3g} m/s² at %{theta:.0f}°<extra></extra>` });
    }
  }
  const polarLayout = baseLayout({ height: 320, polar: { radialaxis: { title: { text: "m/s²" }, angle: 0 }, angularaxis: { direction: "counterclockwise" } },
    legend: { font: { size: 10 } }, margin: { l: 45, r: 45, t: 30, b: 30 } });  // room for the 180° label
  return Promise.all([drawPlot(barNode, bars, barLayout, PLOT_CONFIG), drawPlot(polarNode, polar, polarLayout, PLOT_CONFIG)]);
}
