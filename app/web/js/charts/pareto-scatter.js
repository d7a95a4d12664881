// The Pareto scatter: two objectives chosen from menus, coloured by a third. The stored
// designs (feasible: coloured dots, infeasible: grey crosses), each design once however many
// generations it lived in, and the final Pareto designs (large outlined diamonds, which stand
// for the stored rows of the same design); WebGL for many points, SVG for few (dom.markerType).
// A tooltip names what a click opens. A ring (its own trace, moved by Plotly.restyle) marks
// the Pareto design hovered in the table; box and lasso select pick designs (onSelect).
import { markerType, PLOT_CONFIG, baseLayout, plotly } from "../dom.js";
import { drawPlot } from "./plot.js";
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

export const TRACE_NAMES = { feasible: "Feasible designs", infeasible: "Infeasible designs", pareto: "Pareto designs",
  highlight: "Highlighted design", chosen: "Chosen for comparison" };
const HIGHLIGHT = 3; // the ring's trace, after the three above
const CHOSEN = 4; // the squares around the designs chosen for comparison

// The ring around a hovered Pareto design: no hover of its own (the diamond under it keeps it).
export function highlightTrace(extra = {}) {
  return { type: "scatter", mode: "markers", name: TRACE_NAMES.highlight, showlegend: false, hoverinfo: "skip", x: [], y: [],
    marker: { size: 24, symbol: "circle-open", color: "#111", line: { width: 3 } }, ...extra };
}

function scaled(col, idx, scale) {
  const out = new Float64Array(idx.length);
  for (let i = 0; i < idx.length; i++) out[i] = col[idx[i]] * scale;
  return out;
}

export class ParetoScatter {
  // onHover(k | null): a Pareto diamond hovered (or left); onSelect(hits | null): the points
  // of a box or lasso selection, as {kind, k} / {kind, i} (null: the selection cleared).
  constructor(node, onPick, { onHover = () => {}, onSelect = () => {} } = {}) {
    this.node = node;
    this.onPick = onPick;
    this.onHover = onHover;
    this.onSelect = onSelect;
    this.maps = [];
    this.where = new Map(); // Pareto k -> [x, y] as drawn
    this.highlighted = null;
    this.chosen = { pareto: [], stored: [] };  // Pareto k and stored rows chosen for comparison
    this.revision = 0;
    this.bound = false;
  }

  // view: {x, y, color} objective infos or color "generation"; rows: indices of visible
  // stored designs; paretoRows: indices of visible Pareto designs; selection: null or
  // {rows: Set of stored rows, pareto: Set of Pareto k}, drawn as Plotly's selected points.
  draw(data, view, rows, paretoRows, selection = null) {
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
    const px = traces[2].x, py = traces[2].y;
    this.where = new Map(paretoRows.map((r, j) => [pcols.k[r], [px[j], py[j]]]));
    const ring = this.where.get(this.highlighted);
    traces.push(highlightTrace(ring ? { x: [ring[0]], y: [ring[1]] } : {}));
    this.axes = { cols, x, y };
    const [cx, cy] = this.chosenXY();
    traces.push({ type: "scatter", mode: "markers", name: TRACE_NAMES.chosen, hoverinfo: "skip", x: cx, y: cy,
      showlegend: cx.length > 0, marker: { size: 18, symbol: "square-open", color: "#7b3fb5", line: { width: 2 } } });
    if (selection) {
      const picked = (hit) => (hit.kind === "pareto" ? selection.pareto.has(hit.k) : selection.rows.has(hit.i));
      this.maps.forEach((map, n) => { traces[n].selectedpoints = map.flatMap((hit, p) => (picked(hit) ? [p] : [])); });
    }
    const layout = baseLayout({
      xaxis: { title: { text: withUnit(x) }, zeroline: false },
      yaxis: { title: { text: withUnit(y) }, zeroline: false },
      margin: { l: 70, r: 10, t: 40, b: 55 },
      uirevision: `${x.name}|${y.name}`,
      // a new revision on every draw: the selected points are the ones given here, never
      // Plotly's kept ones (point indices change when the brushing filters the designs)
      selectionrevision: ++this.revision,
    });
    const done = drawPlot(this.node, traces, layout, { ...PLOT_CONFIG, modeBarButtonsToRemove: [] });
    if (!this.bound) {
      this.bound = true;
      this.node.on("plotly_click", (ev) => {
        const p = ev.points?.[0];
        const hit = p && this.maps[p.curveNumber]?.[p.pointIndex];
        if (hit) this.onPick(hit, ev.event);  // the mouse event: a shift-click picks for comparison
      });
      this.node.on("plotly_hover", (ev) => {
        const p = ev.points?.[0];
        const hit = p && this.maps[p.curveNumber]?.[p.pointIndex];
        if (hit?.kind === "pareto") this.onHover(hit.k);
      });
      this.node.on("plotly_unhover", () => this.onHover(null));
      this.node.on("plotly_selected", (ev) => {
        const hits = (ev?.points || []).map((p) => this.maps[p.curveNumber]?.[p.pointIndex]).filter(Boolean);
        this.onSelect(hits.length ? hits : null);
      });
      this.node.on("plotly_deselect", () => this.onSelect(null));
    }
    return done;
  }

  // Where the designs chosen for comparison are drawn: [xs, ys] in display units.
  chosenXY() {
    const xs = [], ys = [];
    for (const k of this.chosen.pareto) { const at = this.where.get(k); if (at) { xs.push(at[0]); ys.push(at[1]); } }
    const { cols, x, y } = this.axes || {};
    for (const i of cols ? this.chosen.stored : []) {
      xs.push(cols[fKey(x.name)][i] * x.scale);
      ys.push(cols[fKey(y.name)][i] * y.scale);
    }
    return [xs, ys];
  }

  // Square the designs chosen for comparison ({pareto: [k], stored: [row]}): one restyle.
  markChosen(chosen) {
    this.chosen = chosen;
    if (!this.node.data || this.node.data.length <= CHOSEN) return;
    const [xs, ys] = this.chosenXY();
    plotly().restyle(this.node, { x: [xs], y: [ys], showlegend: xs.length > 0 }, [CHOSEN]);
  }

  // Ring Pareto design k (null: none): one restyle of the ring's trace, no redraw.
  highlight(k) {
    this.highlighted = k;
    if (!this.node.data || this.node.data.length <= HIGHLIGHT) return;
    const at = this.where.get(k);
    plotly().restyle(this.node, { x: [at ? [at[0]] : []], y: [at ? [at[1]] : []] }, [HIGHLIGHT]);
  }
}
