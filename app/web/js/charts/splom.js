// Scatter matrix of all objectives (lower triangle) on a 2D canvas: stored designs in
// blue (feasible) or grey (infeasible), Pareto designs as red diamonds.
import { fKey } from "../study-data.js";
import { extent, setupCanvas, tickLabel } from "./canvas.js";

const BOTTOM = 44, GAP = 8, FONT = "10px system-ui, sans-serif";

// text cut with "…" to at most max px in ctx's font.
function fitText(ctx, text, max) {
  if (ctx.measureText(text).width <= max) return text;
  let shown = text;
  while (shown.length > 1 && ctx.measureText(`${shown}…`).width > max) shown = shown.slice(0, -1);
  return `${shown.trimEnd()}…`;
}

// An objective's title in at most max px: its display name with the unit if that fits, else
// its short display name (units.js), cut with "…" if even that is too long.
function objectiveTitle(ctx, info, max) {
  return ctx.measureText(info.title).width <= max ? info.title : fitText(ctx, info.short, max);
}

export function drawSplom(node, data, rows, paretoRows) {
  const objs = data.objectives;
  const n = objs.length - 1;
  node.replaceChildren();
  if (n < 1) return Promise.resolve();
  const canvas = document.createElement("canvas");
  canvas.setAttribute("role", "img");
  // The titles drawn may be cut: the full names are in the label and the tooltip.
  const names = `scatter matrix of the objectives: ${objs.map((o) => o.title).join(", ")}`;
  canvas.setAttribute("aria-label", names);
  canvas.title = names;
  node.append(canvas);
  const vals = objs.map((o) => {
    const c = data.cols[fKey(o.name)], p = data.paretoCols[fKey(o.name)];
    const v = Float64Array.from(rows, (i) => c[i] * o.scale);
    const pv = Float64Array.from(paretoRows, (r) => p[r] * o.scale);
    return { v, pv, range: extent([...v, ...pv]) };
  });
  // The left margin holds the widest y tick label, then the rotated row title.
  const scratch = document.createElement("canvas").getContext("2d");
  scratch.font = FONT;
  const tickW = Math.ceil(Math.max(...vals.slice(1).flatMap((V) => V.range.map((v) => scratch.measureText(tickLabel(v)).width))));
  const LEFT = tickW + 22;
  const width = Math.min(Math.max(node.clientWidth || 900, 600), 1100);
  const cell = (width - LEFT - GAP * n) / n;
  const height = cell * n + GAP * n + BOTTOM;
  const ctx = setupCanvas(canvas, width, height);
  const feasible = Uint8Array.from(rows, (i) => data.cols.feasible[i]);
  ctx.font = FONT;
  // Each text's box [left, top, right, bottom] in CSS px of the canvas, for the layout tests.
  const boxes = [];
  const label = (text, x, y, align) => {
    ctx.textAlign = align;
    ctx.fillText(text, x, y);
    const t = ctx.measureText(text);
    const left = align === "left" ? x : align === "right" ? x - t.width : x - t.width / 2;
    boxes.push({ text, box: [left, y - t.actualBoundingBoxAscent, left + t.width, y + t.actualBoundingBoxDescent] });
  };
  // Rotated a quarter turn anticlockwise about (x, y): the text runs upwards, its top to the left.
  const rowTitle = (text, x, y) => {
    ctx.save(); ctx.translate(x, y); ctx.rotate(-Math.PI / 2); ctx.textAlign = "center";
    ctx.fillText(text, 0, 0); ctx.restore();
    const t = ctx.measureText(text);
    boxes.push({ text, box: [x - t.actualBoundingBoxAscent, y - t.width / 2, x + t.actualBoundingBoxDescent, y + t.width / 2] });
  };
  for (let row = 0; row < n; row++) {
    for (let col = 0; col <= row; col++) {
      const yi = row + 1, xi = col; // y objective below the diagonal
      const x0 = LEFT + col * (cell + GAP), y0 = row * (cell + GAP);
      const X = vals[xi], Y = vals[yi];
      const sx = (v) => x0 + ((v - X.range[0]) / (X.range[1] - X.range[0])) * cell;
      const sy = (v) => y0 + cell - ((v - Y.range[0]) / (Y.range[1] - Y.range[0])) * cell;
      ctx.strokeStyle = "#d6dae1"; ctx.strokeRect(x0, y0, cell, cell);
      for (const [fill, want] of [["rgba(150,150,150,0.35)", 0], ["rgba(31,95,191,0.35)", 1]]) {
        ctx.fillStyle = fill;
        for (let r = 0; r < X.v.length; r++) {
          if (feasible[r] !== want) continue;
          const px = sx(X.v[r]), py = sy(Y.v[r]);
          if (Number.isFinite(px) && Number.isFinite(py)) ctx.fillRect(px - 1, py - 1, 2.2, 2.2);
        }
      }
      ctx.fillStyle = "#d7263d";
      for (let r = 0; r < X.pv.length; r++) {
        const px = sx(X.pv[r]), py = sy(Y.pv[r]);
        if (!Number.isFinite(px) || !Number.isFinite(py)) continue;
        ctx.beginPath(); ctx.moveTo(px, py - 4); ctx.lineTo(px + 4, py); ctx.lineTo(px, py + 4); ctx.lineTo(px - 4, py); ctx.fill();
      }
      ctx.fillStyle = "#5b6577";
      if (row === n - 1) {
        label(objectiveTitle(ctx, objs[xi], cell - 4), x0 + cell / 2, y0 + cell + 26, "center");
        label(tickLabel(X.range[0]), x0, y0 + cell + 12, "left");
        label(tickLabel(X.range[1]), x0 + cell, y0 + cell + 12, "right");
      }
      if (col === 0) {
        rowTitle(objectiveTitle(ctx, objs[yi], cell - 4), LEFT - tickW - 8, y0 + cell / 2);
        label(tickLabel(Y.range[1]), LEFT - 4, y0 + 9, "right");
        label(tickLabel(Y.range[0]), LEFT - 4, y0 + cell, "right");
      }
    }
  }
  canvas.labelBoxes = boxes;
  node.dataset.points = String(rows.length);
  return Promise.resolve();
}
