// The mount layout in 3D (mm, ISO 8855 axes: x forward, y left, z up): the powertrain CG,
// the mounts (rubber: squares with their local u, v, w axes; rods: along their axis), the
// torque roll axis (TRA) through the CG and the crank axis.
import { NARROW_PX, PLOT_CONFIG, baseLayout, react } from "../dom.js";

const MM = 1e3;
const P = (v) => v.map((c) => c * MM);

function segment(centre, dir, half) {
  return [0, 1, 2].map((c) => [centre[c] - dir[c] * half, centre[c] + dir[c] * half]);
}

export function layoutTraces(detail, { suffix = "", faded = false } = {}) {
  const g = detail.geometry;
  const cg = P(g.powertrain_cg);
  const traces = [];
  const opacity = faded ? 0.45 : 1;
  traces.push({ type: "scatter3d", mode: "markers+text", name: `Powertrain CG${suffix}`, x: [cg[0]], y: [cg[1]], z: [cg[2]],
    text: ["CG"], textposition: "top center", marker: { size: 7, color: "#1d2330", symbol: "circle" }, opacity });
  const rubber = g.mounts.filter((m) => m.kind !== "rod"), rods = g.mounts.filter((m) => m.kind === "rod");
  traces.push({ type: "scatter3d", mode: "markers+text", name: `Rubber mounts${suffix}`,
    x: rubber.map((m) => m.position[0] * MM), y: rubber.map((m) => m.position[1] * MM), z: rubber.map((m) => m.position[2] * MM),
    text: rubber.map((m) => m.name), textposition: "top center",
    hovertext: rubber.map((m) => `${m.name}: k0 = ${m.k0.map((k) => (k / 1e3).toFixed(0)).join(" / ")} N/mm (u/v/w)`), hoverinfo: "text",
    marker: { size: 6, symbol: "square", color: faded ? "#8fb0e0" : "#1f5fbf" }, opacity });
  // Rods: a bar along the rod axis through its elastic centre.
  const rx = [], ry = [], rz = [];
  for (const m of rods) {
    const [sx, sy, sz] = segment(P(m.position), m.axes[0], 90);
    rx.push(...sx, null); ry.push(...sy, null); rz.push(...sz, null);
  }
  traces.push({ type: "scatter3d", mode: "lines", name: `Torque rods${suffix}`, x: rx, y: ry, z: rz,
    line: { width: 8, color: faded ? "#e8b48a" : "#c05600" }, opacity, hoverinfo: "name" });
  traces.push({ type: "scatter3d", mode: "markers+text", name: `Rod centres${suffix}`, showlegend: false,
    x: rods.map((m) => m.position[0] * MM), y: rods.map((m) => m.position[1] * MM), z: rods.map((m) => m.position[2] * MM),
    text: rods.map((m) => m.name), textposition: "bottom center",
    hovertext: rods.map((m) => `${m.name}: axial k0 = ${(m.k0[0] / 1e3).toFixed(0)} N/mm`), hoverinfo: "text",
    marker: { size: 5, symbol: "diamond", color: "#c05600" }, opacity });
  // Local axes of the rubber mounts (u red, v green, w blue), 40 mm long.
  if (!faded) {
    ["#d7263d", "#1b7f3b", "#1f5fbf"].forEach((color, a) => {
      const ax = [], ay = [], az = [];
      for (const m of rubber) {
        const p = P(m.position), d = m.axes[a];
        ax.push(p[0], p[0] + d[0] * 40, null); ay.push(p[1], p[1] + d[1] * 40, null); az.push(p[2], p[2] + d[2] * 40, null);
      }
      traces.push({ type: "scatter3d", mode: "lines", name: `mount ${"uvw"[a]} axes`, legendgroup: "mount axes", x: ax, y: ay, z: az,
        line: { width: 3, color }, hoverinfo: "skip" });
    });
  }
  // CG to mounts, to read the lever arms.
  const lx = [], ly = [], lz = [];
  for (const m of g.mounts) { const p = P(m.position); lx.push(cg[0], p[0], null); ly.push(cg[1], p[1], null); lz.push(cg[2], p[2], null); }
  traces.push({ type: "scatter3d", mode: "lines", name: `lever arms${suffix}`, x: lx, y: ly, z: lz,
    line: { width: 1, color: "#9aa5b8", dash: "dot" }, hoverinfo: "skip", showlegend: false, opacity });
  const tra = detail.evaluation?.tra?.direction;
  if (tra) {
    const [x, y, z] = segment(cg, tra, 550);
    traces.push({ type: "scatter3d", mode: "lines", name: `TRA${suffix}`, x, y, z, line: { width: 6, color: faded ? "#c7a0d8" : "#7b2cbf" },
      hovertext: `TRA, ${detail.evaluation.tra.angle_to_crank_deg.toFixed(1)}° from the crank axis`, hoverinfo: "text", opacity });
  }
  if (g.crank_axis && !faded) {
    const [x, y, z] = segment(cg, g.crank_axis, 550);
    traces.push({ type: "scatter3d", mode: "lines", name: "crank axis", x, y, z, line: { width: 3, color: "#555", dash: "dash" }, hoverinfo: "name" });
  }
  return traces;
}

// The axes' titles name the ISO 8855 directions. Ticks (Plotly's nticks, an upper bound for
// a step of 1, 2 or 5 × 10^n): `most` on the longest axis and fewer on a shorter one, as its
// length says, but not below `fewest`; Plotly's own choice put 8 on a fore-aft axis of
// 350 mm, piled on 90 px. A phone's scene has room for fewer.
const AXIS_NAMES = { x: "x forward", y: "y left", z: "z up" };
const TICKS = { wide: [5, 6], narrow: [4, 5] };  // [fewest, most]
// The camera looks from behind, right and above. A perspective keeps the scene as high as its
// box whatever the width, so a narrow box (a phone) moves the eye away until the scene's
// width fits too; and the axis titles and ticks keep their size in px, so the smaller the
// box the more room they take (TITLE_PX).
const EYE = { x: -1.5, y: -1.6, z: 0.9 };
const EYE_ROOM = 0.95;
const WIDE_ASPECT = 1.35;  // width / height of a scene the base eye fits
const TITLE_PX = 120;
const HEIGHT = 460, MIN_HEIGHT = 280;  // px

function extents(traces) {
  return ["x", "y", "z"].map((c) => {
    const v = traces.flatMap((t) => t[c]).filter((x) => x !== null && Number.isFinite(x));
    return v.length ? Math.max(...v) - Math.min(...v) : 0;
  });
}

// The layout of the scene in a chart of width × height px.
export function layoutFigure(traces, width, height) {
  const span = extents(traces), longest = Math.max(...span) || 1;
  const wide = width >= NARROW_PX;
  const [fewest, most] = TICKS[wide ? "wide" : "narrow"];
  const axis = (c, i) => ({
    title: { text: `${AXIS_NAMES[c]} [mm]`, font: { size: 12 } },
    nticks: Math.max(fewest, Math.round((most * span[i]) / longest)),
    tickfont: { size: 10 },
    backgroundcolor: "#f7f8fa", gridcolor: "#d6dae1",
  });
  // the legend beside the scene (a desktop) or under it (a phone, js/dom.js fitLegend):
  // over the scene it hid ticks and titles
  const legendPx = wide ? legendWidth(traces, width) : 0;
  const aspect = (width - legendPx) / height;
  const zoom = EYE_ROOM * Math.max(1, WIDE_ASPECT / aspect) * (1 + TITLE_PX / (width - legendPx));
  return baseLayout({
    height, margin: { l: 0, r: 0, t: 10, b: 0 },
    legend: { x: 1, xanchor: "right", y: 1, yanchor: "top", bgcolor: "rgba(255,255,255,0)", font: { size: 11 } },
    scene: {
      domain: { x: [0, 1 - legendPx / width], y: [0, 1] },
      xaxis: axis("x", 0), yaxis: axis("y", 1), zaxis: axis("z", 2), aspectmode: "data",
      camera: { eye: { x: EYE.x * zoom, y: EYE.y * zoom, z: EYE.z * zoom }, up: { x: 0, y: 0, z: 1 } },
    },
  });
}

// The legend's width beside the scene: its longest entry at 11 px (about 6.5 px a character)
// after the symbol, at most 40 % of the chart (a comparison's names are long).
function legendWidth(traces, width) {
  const longest = Math.max(...traces.filter((t) => t.showlegend !== false).map((t) => t.name.length));
  return Math.min(0.4 * width, 50 + 6.5 * longest);
}

export function drawLayout(node, detail, other = null) {
  const traces = layoutTraces(detail);
  if (other) traces.push(...layoutTraces(other, { suffix: ` (${other.title})`, faded: true }));
  const width = node.clientWidth || window.innerWidth;
  // a phone's scene is about as high as wide: a taller box only pushed the legend away
  const layout = layoutFigure(traces, width, width >= NARROW_PX ? HEIGHT : Math.max(MIN_HEIGHT, Math.min(HEIGHT, Math.round(width))));
  passWheelToPage(node);
  // The wheel scrolls the page, not the scene (the page is long); the scene still zooms
  // with the mode bar's zoom tool and a drag.
  return react(node, traces, layout, { ...PLOT_CONFIG, scrollZoom: false });
}

// scrollZoom: false stops the zoom, but the 3D camera's own wheel listener still cancels
// the event, so the page would not scroll: stop the event above the scene (capture phase)
// and the browser scrolls the page as over any other card.
function passWheelToPage(node) {
  if (node.dataset.wheelToPage) return;
  node.dataset.wheelToPage = "1";
  node.addEventListener("wheel", (ev) => ev.stopPropagation(), { capture: true });
}
