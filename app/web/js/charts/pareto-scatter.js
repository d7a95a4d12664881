// The Pareto scatter: two objectives chosen from menus, coloured by a third. The stored
// designs (feasible: coloured dots, infeasible: grey crosses), each design once however many
// generations it lived in, and the final Pareto designs (large outlined diamonds, which stand
// for the stored rows of the same design); WebGL for many points, SVG for few (dom.markerType).
// A tooltip names what a click opens.
import { markerType, PLOT_CONFIG, baseLayout, react } from "../dom.js";
import { fKey, xKey } from "../study-data.js";
import { fmt, withUnit } from "../units.js";

const KEY_VARIABLES = 8; // variables listed in a tooltip (the first of the study's list)

// Tooltip lines of one design: every objective in display units, the colour value, and
// the first design variables. col(key) gives that design's stored (SI) value of a column.
function tooltip(data, title, col, color) {
  const line = (info, v) => `${info.label}: ${fmt(v * info.scale)}${info.unit && info.unit !== "–" ? " " + info.unit : ""}`;
  const lines = [`<b>${title}</b>`, ...data.objectives.map((o) => line(o, col(fKey(o.name))))];
  if (color !== "generation") lines.push(`colour: ${line(color, col(fKey(color.name)))}`);
  lines.push(...data.variables.slice(0, KEY_VARIABLES).map((v) => line(v, col(xKey(v.name)))));
  return lines.join("<br>");
}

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
    for (const i of data.distinct(rows)) (cols.feasible[i] ? feasible : infeasible).push(i);
    const storedTip = (i) => tooltip(data, `${data.storedName(i)}: click for detail`, (k) => cols[k]?.[i], color);
    const paretoTip = (r) => tooltip(data, `Pareto design #${pcols.k[r]}: click for detail`, (k) => pcols[k]?.[r], color);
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
        hovertemplate: "%{text}<extra>feasible</extra>",
        text: feasible.map(storedTip),
      },
      {
        type, mode: "markers", name: TRACE_NAMES.infeasible,
        x: scaled(cols[fKey(x.name)] || [], infeasible, x.scale), y: scaled(cols[fKey(y.name)] || [], infeasible, y.scale),
        marker: { size: 5, symbol: "x", color: "rgba(120,120,120,0.45)" },
        hovertemplate: "%{text}<extra>infeasible</extra>",
        text: infeasible.map(storedTip),
      },
      {
        type, mode: "markers", name: TRACE_NAMES.pareto,
        x: scaled(pcols[fKey(x.name)], paretoRows, x.scale), y: scaled(pcols[fKey(y.name)], paretoRows, y.scale),
        marker: { size: 12, symbol: "diamond", color: pColor, ...colorAxis, showscale: false, line: { color: "#d7263d", width: 2 } },
        hovertemplate: "%{text}<extra>Pareto</extra>",
        text: paretoRows.map(paretoTip),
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
