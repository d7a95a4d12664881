// The Pareto scatter: two objectives chosen from menus, coloured by a third. All stored
// designs (feasible: coloured dots, infeasible: grey crosses) and the final Pareto designs
// (large outlined diamonds); WebGL for many points, SVG for few (dom.markerType).
import { markerType, PLOT_CONFIG, baseLayout, react } from "../dom.js";
import { fKey } from "../study-data.js";
import { withUnit } from "../units.js";

export const TRACE_NAMES = { feasible: "Feasible designs", infeasible: "Infeasible designs", pareto: "Pareto designs" };

function scaled(col, idx, scale) {
  const out = new Float64Array(idx.length);
  for (let i = 0; i < idx.length; i++) out[i] = col[idx[i]] * scale;
  return out;
}

export class ParetoScatter {
  constructor(node, onPick) {
    this.node = node;
    this.onPick = onPick;
    this.maps = [];
    this.bound = false;
  }

  // view: {x, y, color} objective infos or color "generation"; rows: indices of visible
  // stored designs; paretoRows: indices of visible Pareto designs.
  draw(data, view, rows, paretoRows) {
    const { x, y, color } = view;
    const cols = data.cols, pcols = data.paretoCols;
    const feasible = [], infeasible = [];
    for (const i of rows) (cols.feasible[i] ? feasible : infeasible).push(i);
    const colorOf = (c, idx) => (color === "generation" ? Array.from(idx, (i) => cols.gen[i]) : scaled(c[fKey(color.name)], idx, color.scale));
    const cLabel = color === "generation" ? "Generation" : withUnit(color);
    const pColor = color === "generation" ? paretoRows.map(() => data.lastGeneration ?? 0) : scaled(pcols[fKey(color.name)], paretoRows, color.scale);
    const all = colorOf(cols, feasible);
    let cmin = Infinity, cmax = -Infinity;
    for (const arr of [all, pColor]) for (const v of arr) if (Number.isFinite(v)) { cmin = Math.min(cmin, v); cmax = Math.max(cmax, v); }
    if (!(cmin < cmax)) { cmin = Number.isFinite(cmin) ? cmin - 1 : 0; cmax = cmin + 2; }
    const colorAxis = { cmin, cmax, colorscale: "Viridis" };
    const type = markerType(rows.length + paretoRows.length);
    const traces = [
      {
        type, mode: "markers", name: TRACE_NAMES.feasible,
        x: scaled(cols[fKey(x.name)] || [], feasible, x.scale), y: scaled(cols[fKey(y.name)] || [], feasible, y.scale),
        marker: { size: 5, opacity: 0.65, color: all, ...colorAxis, showscale: true, colorbar: { title: { text: cLabel, side: "right" }, thickness: 12 } },
        hovertemplate: `${x.short}: %{x:.4g}<br>${y.short}: %{y:.4g}<br>%{text}<extra>feasible</extra>`,
        text: feasible.map((i) => `generation ${cols.gen[i]}, design ${cols.idx[i]}`),
      },
      {
        type, mode: "markers", name: TRACE_NAMES.infeasible,
        x: scaled(cols[fKey(x.name)] || [], infeasible, x.scale), y: scaled(cols[fKey(y.name)] || [], infeasible, y.scale),
        marker: { size: 5, symbol: "x", color: "rgba(120,120,120,0.45)" },
        hovertemplate: `${x.short}: %{x:.4g}<br>${y.short}: %{y:.4g}<br>%{text}<extra>infeasible</extra>`,
        text: infeasible.map((i) => `generation ${cols.gen[i]}, design ${cols.idx[i]}`),
      },
      {
        type, mode: "markers", name: TRACE_NAMES.pareto,
        x: scaled(pcols[fKey(x.name)], paretoRows, x.scale), y: scaled(pcols[fKey(y.name)], paretoRows, y.scale),
        marker: { size: 12, symbol: "diamond", color: pColor, ...colorAxis, showscale: false, line: { color: "#d7263d", width: 2 } },
        hovertemplate: `${x.short}: %{x:.4g}<br>${y.short}: %{y:.4g}<br>Pareto design %{text}<extra>click for detail</extra>`,
        text: paretoRows.map((r) => String(pcols.k[r])),
      },
    ];
    this.maps = [feasible.map((i) => ({ kind: "design", i })), infeasible.map((i) => ({ kind: "design", i })),
      paretoRows.map((r) => ({ kind: "pareto", k: pcols.k[r] }))];
    const layout = baseLayout({
      xaxis: { title: { text: withUnit(x) }, zeroline: false },
      yaxis: { title: { text: withUnit(y) }, zeroline: false },
      legend: { orientation: "h", y: 1.08, x: 0 },
      margin: { l: 70, r: 10, t: 40, b: 55 },
      uirevision: `${x.name}|${y.name}`,
    });
    const done = react(this.node, traces, layout, PLOT_CONFIG);
    if (!this.bound) {
      this.bound = true;
      this.node.on("plotly_click", (ev) => {
        const p = ev.points?.[0];
        const hit = p && this.maps[p.curveNumber]?.[p.pointIndex];
        if (hit) this.onPick(hit);
      });
    }
    return done;
  }
}
