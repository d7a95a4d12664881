// The comparison's own charts, one colour per design (charts/palette.js): per mount axis the
// largest |deflection| over the design's converged load cases, with the study's deflection
// constraint; per seat-floor point and part the |vertical acceleration| at idle. The sweep and
// the Monte Carlo clouds are the design page's charts (design/response.js), overlaid.
import { PLOT_CONFIG, baseLayout } from "../dom.js";
import { designColor } from "../charts/palette.js";
import { drawPlot } from "../charts/plot.js";
import { constraintLabel, deflectionRows } from "../design/load-cases.js";

const PARTS = ["bounce", "roll", "pitch", "total"];

// One bar per design and mount axis; the axes of every design, in the first design's order.
export function drawDeflections(node, designs, constraint) {
  const labels = [...new Set(designs.flatMap((d) => deflectionRows(d).cats.map((c) => c.label)))];
  const traces = designs.map((d, n) => {
    const { cats, cases, value } = deflectionRows(d);
    const byLabel = new Map(cats.map((c) => [c.label, c]));
    const y = labels.map((label) => {
      const cat = byLabel.get(label);
      return cat && cases.length ? Math.max(...cases.map((c) => value(c, cat))) * 1e3 : null;
    });
    return { type: "bar", name: d.title, legendgroup: d.title, x: labels, y, marker: { color: designColor(n) },
      hovertemplate: `${d.title}<br>%{x}: %{y:.2f} mm (largest over the converged load cases)<extra></extra>` };
  });
  if (constraint && constraint.stat === "mean") {
    traces.push({ type: "scatter", mode: "lines", name: constraintLabel(constraint), x: [labels[0], labels[labels.length - 1]],
      y: [constraint.max * 1e3, constraint.max * 1e3], line: { color: "#b3261e", width: 2, dash: "dash" },
      hovertemplate: `${constraintLabel(constraint)} (the study's constraint)<extra></extra>` });
  }
  const layout = baseLayout({ barmode: "group", height: 360, margin: { l: 60, r: 10, t: 40, b: 60 },
    yaxis: { title: { text: "Largest |deflection| over the load cases [mm]" }, rangemode: "tozero" } });
  return drawPlot(node, traces, layout, PLOT_CONFIG);
}

// One bar per design at each point and part (bounce, roll, pitch and their total).
export function drawContributionBars(node, designs) {
  const shown = designs.map((d, n) => ({ d, n })).filter(({ d }) => d.seat_contributions);
  if (!shown.length) {
    node.replaceChildren(document.createTextNode("No design here has seat-floor contributions (the API computes them for the final Pareto designs)."));
    return Promise.resolve();
  }
  const points = [...new Set(shown.flatMap(({ d }) => Object.keys(d.seat_contributions)))];
  const x = [points.flatMap((p) => PARTS.map(() => p)), points.flatMap(() => PARTS)];  // a two-level axis: point, part
  const traces = shown.map(({ d, n }) => ({
    type: "bar", name: d.title, legendgroup: d.title, x,
    y: points.flatMap((p) => PARTS.map((part) => { const v = d.seat_contributions[p]?.[part]; return v ? Math.hypot(...v) : null; })),
    marker: { color: designColor(n) },
    hovertemplate: `${d.title}<br>%{x}: %{y:.3g} m/s²<extra></extra>`,
  }));
  const layout = baseLayout({ barmode: "group", height: 360, margin: { l: 60, r: 10, t: 40, b: 60 },
    yaxis: { title: { text: "|Vertical acceleration| at idle [m/s²]" } } });
  return drawPlot(node, traces, layout, PLOT_CONFIG);
}
