// The mount layout in 3D (mm, ISO 8855 axes: x forward, y left, z up): the powertrain CG,
// the mounts (rubber: squares with their local u, v, w axes; rods: along their axis), the
// torque roll axis (TRA) through the CG and the crank axis.
import { PLOT_CONFIG, baseLayout, react } from "../dom.js";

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

export function drawLayout(node, detail, other = null) {
  const traces = layoutTraces(detail);
  if (other) traces.push(...layoutTraces(other, { suffix: ` (${other.title})`, faded: true }));
  const axis = (t) => ({ title: { text: `${t} [mm]` }, backgroundcolor: "#f7f8fa", gridcolor: "#d6dae1" });
  const layout = baseLayout({
    height: 460, margin: { l: 0, r: 0, t: 10, b: 0 }, legend: { x: 0, y: 1, bgcolor: "rgba(255,255,255,0.7)", font: { size: 11 } },
    scene: { xaxis: axis("x"), yaxis: axis("y"), zaxis: axis("z"), aspectmode: "data",
      camera: { eye: { x: -1.5, y: -1.6, z: 0.9 }, up: { x: 0, y: 0, z: 1 } } },
  });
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
