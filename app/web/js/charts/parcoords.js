// Parallel coordinates of the objectives and the design variables on a 2D canvas.
// Brushing: drag along an axis to select a range (one per axis); click an axis without
// dragging to clear its range. The ranges filter the other charts through onBrush.
// Axis labels stand at 45° above the axes with the room they need (at most LABEL_MAX px
// long, cut with "…"); the full name is the tooltip of the label and of the axis.
import { el } from "../dom.js";
import { fKey, xKey } from "../study-data.js";
import { extent, minMax, setupCanvas, tickLabel, viridis } from "./canvas.js";

const BOTTOM = 28, SIDE = 46, PLOT_HEIGHT = 306, AXIS_HIT = 14, BINS = 12;
const FONT = "11px system-ui, sans-serif";
const LABEL_ANGLE = Math.PI / 4, LABEL_MAX = 150, LABEL_GAP = 22, LABEL_LINE = 13;

export class ParallelCoordinates {
  constructor(node, onBrush) {
    this.node = node;
    this.onBrush = onBrush;
    this.lines = el("canvas", { class: "pc-lines", "aria-hidden": "true" });
    this.overlay = el("canvas", { class: "pc-overlay", role: "img", "aria-label": "parallel coordinates; drag along an axis to brush" });
    node.style.position = "relative";
    this.overlay.style.position = "absolute";
    this.overlay.style.left = "0";
    this.overlay.style.top = "0";
    this.overlay.style.cursor = "crosshair";
    node.replaceChildren(this.lines, this.overlay);
    this.dims = [];
    this.ranges = new Map(); // dimension index -> [lo, hi] in display units
    this.bindPointer();
  }

  // rows: the stored designs shown (generation filter), not reduced by the brush itself.
  draw(data, rows, colorInfo, variablePaths) {
    const dims = [];
    const add = (key, info) => {
      const col = data.cols[key];
      if (!col) return;
      const values = new Float64Array(rows.length);
      for (let r = 0; r < rows.length; r++) values[r] = col[rows[r]] * info.scale;
      // the short display name on the axis (units.js), the full one in its tooltip
      dims.push({ key, scale: info.scale, label: info.short, full: info.title, name: info.name, values, range: extent(values) });
    };
    data.objectives.forEach((o) => add(fKey(o.name), o));
    data.variables.filter((v) => variablePaths.includes(v.name)).forEach((v) => add(xKey(v.name), v));
    const keep = new Map();
    for (const [j, r] of this.ranges) { const key = this.dims[j]?.key; const nj = dims.findIndex((d) => d.key === key); if (nj >= 0) keep.set(nj, r); }
    this.ranges = keep;
    this.dims = dims;
    this.n = rows.length;
    const cvals = colorInfo === "generation" ? Float64Array.from(rows, (i) => data.cols.gen[i])
      : Float64Array.from(rows, (i) => data.cols[fKey(colorInfo.name)][i]);
    const [cmin, cmax] = minMax(cvals);
    this.colorBin = new Uint8Array(rows.length);
    for (let r = 0; r < rows.length; r++) this.colorBin[r] = Math.min(BINS - 1, Math.max(0, Math.floor(((cvals[r] - cmin) / (cmax - cmin || 1)) * BINS)));
    this.layoutLabels();
    this.width = Math.max(this.node.parentElement?.clientWidth || 1200, 80 * dims.length + SIDE + this.right);
    this.node.style.width = `${this.width}px`;
    this.node.style.height = `${this.height}px`;
    this.render();
    return Promise.resolve();
  }

  // The labels as drawn (cut to LABEL_MAX px) and the room above and right of the axes they take.
  layoutLabels() {
    const ctx = document.createElement("canvas").getContext("2d");
    ctx.font = FONT;
    let longest = 0;
    for (const d of this.dims) {
      d.shown = d.label;
      if (ctx.measureText(d.shown).width > LABEL_MAX) {
        while (d.shown.length > 1 && ctx.measureText(`${d.shown}…`).width > LABEL_MAX) d.shown = d.shown.slice(0, -1);
        d.shown = `${d.shown.trimEnd()}…`;
      }
      d.shownWidth = ctx.measureText(d.shown).width;
      longest = Math.max(longest, d.shownWidth);
    }
    this.top = Math.ceil(LABEL_GAP + longest * Math.sin(LABEL_ANGLE) + LABEL_LINE);
    const last = this.dims[this.dims.length - 1];
    this.right = Math.max(SIDE, Math.ceil((last?.shownWidth || 0) * Math.cos(LABEL_ANGLE) + 8));
    this.height = this.top + PLOT_HEIGHT + BOTTOM;
  }

  // The plot's vertical extent in CSS px from the canvas top (tests brush inside it).
  get plotTop() { return this.top; }
  get plotBottom() { return this.height - BOTTOM; }

  x(j) { return SIDE + (j * (this.width - SIDE - this.right)) / Math.max(1, this.dims.length - 1); }
  y(d, v) { return this.top + (1 - (v - d.range[0]) / (d.range[1] - d.range[0])) * PLOT_HEIGHT; }
  valueAt(d, y) { return d.range[0] + (1 - (y - this.top) / PLOT_HEIGHT) * (d.range[1] - d.range[0]); }

  // The axis whose label or line is under the point, or -1: its full name is the tooltip.
  axisAt(px, py) {
    for (let j = 0; j < this.dims.length; j++) {
      const x = this.x(j);
      if (Math.abs(x - px) <= AXIS_HIT && py >= this.top - 16 && py <= this.plotBottom + 16) return j;
      // the label's own frame: along the text from its start, and across it
      const dx = px - (x - 2), dy = py - (this.top - LABEL_GAP);
      const along = dx * Math.cos(LABEL_ANGLE) - dy * Math.sin(LABEL_ANGLE);
      const across = dx * Math.sin(LABEL_ANGLE) + dy * Math.cos(LABEL_ANGLE);
      if (along >= 0 && along <= this.dims[j].shownWidth && across >= -LABEL_LINE + 2 && across <= 3) return j;
    }
    return -1;
  }

  selected(r) {
    for (const [j, [lo, hi]] of this.ranges) { const v = this.dims[j].values[r]; if (!(v >= lo && v <= hi)) return false; }
    return true;
  }

  render() {
    const ctx = setupCanvas(this.lines, this.width, this.height);
    const dims = this.dims;
    const top = this.top;
    const xs = dims.map((_, j) => this.x(j));
    const ys = dims.map((d) => { const s = PLOT_HEIGHT / (d.range[1] - d.range[0]); return [d.range[1], s]; });
    const paths = Array.from({ length: BINS }, () => new Path2D());
    const dim = new Path2D();
    for (let r = 0; r < this.n; r++) {
      const path = this.ranges.size && !this.selected(r) ? dim : paths[this.colorBin[r]];
      let pen = false;
      for (let j = 0; j < dims.length; j++) {
        const v = dims[j].values[r];
        if (!Number.isFinite(v)) { pen = false; continue; }
        const y = top + (ys[j][0] - v) * ys[j][1];
        if (pen) path.lineTo(xs[j], y); else { path.moveTo(xs[j], y); pen = true; }
      }
    }
    ctx.lineWidth = 1;
    ctx.globalAlpha = 0.25;
    ctx.strokeStyle = "#c3c8d0";
    ctx.stroke(dim);
    ctx.globalAlpha = this.n > 2000 ? 0.18 : 0.55;
    paths.forEach((p, b) => { ctx.strokeStyle = viridis((b + 0.5) / BINS); ctx.stroke(p); });
    ctx.globalAlpha = 1;
    this.renderOverlay();
  }

  renderOverlay(drag = null) {
    const ctx = setupCanvas(this.overlay, this.width, this.height);
    const top = this.top, bottom = this.plotBottom;
    ctx.font = FONT;
    ctx.fillStyle = "#1d2330";
    ctx.strokeStyle = "#1d2330";
    this.dims.forEach((d, j) => {
      const x = this.x(j);
      ctx.lineWidth = 1;
      ctx.beginPath(); ctx.moveTo(x, top); ctx.lineTo(x, bottom); ctx.stroke();
      ctx.save(); ctx.translate(x - 2, top - LABEL_GAP); ctx.rotate(-LABEL_ANGLE);
      ctx.textAlign = "left"; ctx.fillText(d.shown, 0, 0); ctx.restore();
      ctx.textAlign = "center"; ctx.fillStyle = "#5b6577";
      ctx.fillText(tickLabel(d.range[1]), x, top - 6);
      ctx.fillText(tickLabel(d.range[0]), x, bottom + 14);
      ctx.fillStyle = "#1d2330";
      const r = drag && drag.j === j ? [Math.min(drag.a, drag.b), Math.max(drag.a, drag.b)] : this.ranges.get(j);
      if (r) {
        const y1 = this.y(d, r[1]), y0 = this.y(d, r[0]);
        ctx.fillStyle = "rgba(255,159,28,0.35)"; ctx.strokeStyle = "#d97b00";
        ctx.fillRect(x - 7, y1, 14, y0 - y1); ctx.strokeRect(x - 7, y1, 14, y0 - y1);
        ctx.fillStyle = "#1d2330"; ctx.strokeStyle = "#1d2330";
      }
    });
  }

  bindPointer() {
    let drag = null;
    const pos = (ev) => { const b = this.overlay.getBoundingClientRect(); return [ev.clientX - b.left, ev.clientY - b.top]; };
    this.overlay.addEventListener("pointerdown", (ev) => {
      const [px, py] = pos(ev);
      const j = this.dims.findIndex((_, k) => Math.abs(this.x(k) - px) <= AXIS_HIT);
      if (j < 0 || py < this.top - 4 || py > this.plotBottom + 4) return;
      const v = this.valueAt(this.dims[j], py);
      drag = { j, a: v, b: v, y0: py, moved: false };
      this.overlay.setPointerCapture(ev.pointerId);
      ev.preventDefault();
    });
    this.overlay.addEventListener("pointermove", (ev) => {
      if (!drag) {
        const j = this.axisAt(...pos(ev));
        this.overlay.title = j < 0 ? "" : `${this.dims[j].full} (${this.dims[j].name})`;
        return;
      }
      const [, py] = pos(ev);
      drag.b = this.valueAt(this.dims[drag.j], Math.min(this.plotBottom, Math.max(this.top, py)));
      drag.moved = drag.moved || Math.abs(py - drag.y0) > 3;
      this.renderOverlay(drag);
    });
    this.overlay.addEventListener("pointerup", () => {
      if (!drag) return;
      if (drag.moved) this.ranges.set(drag.j, [Math.min(drag.a, drag.b), Math.max(drag.a, drag.b)]);
      else this.ranges.delete(drag.j);
      drag = null;
      this.render();
      this.emit();
    });
  }

  // The brushed ranges in stored (SI) units, by column key.
  brushed() {
    const out = new Map();
    for (const [j, [lo, hi]] of this.ranges) {
      const d = this.dims[j];
      out.set(d.key, [[lo / d.scale, hi / d.scale].sort((a, b) => a - b)]);
    }
    return out;
  }

  // Brush programmatically (tests, keyboard-free use): key -> [lo, hi] in display units.
  setRange(key, lo, hi) {
    const j = this.dims.findIndex((d) => d.key === key);
    if (j < 0) return;
    this.ranges.set(j, [Math.min(lo, hi), Math.max(lo, hi)]);
    this.render();
    this.emit();
  }

  emit() { this.onBrush(this.brushed()); }

  clear() { this.ranges.clear(); this.render(); }
}
