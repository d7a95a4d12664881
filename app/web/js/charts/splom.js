// Scatter matrix of all objectives (lower triangle) on a 2D canvas: stored designs in
// blue (feasible) or grey (infeasible), Pareto designs as red diamonds.
import { fKey } from "../study-data.js";
import { extent, setupCanvas, tickLabel } from "./canvas.js";

const LEFT = 64, BOTTOM = 44, GAP = 8;

export function drawSplom(node, data, rows, paretoRows) {
  const objs = data.objectives;
  const n = objs.length - 1;
  node.replaceChildren();
  if (n < 1) return Promise.resolve();
  const canvas = document.createElement("canvas");
  canvas.setAttribute("role", "img");
  canvas.setAttribute("aria-label", "scatter matrix of the objectives");
  node.append(canvas);
  const width = Math.min(Math.max(node.clientWidth || 900, 600), 1100);
  const cell = (width - LEFT - GAP * n) / n;
  const height = LEFT * 0 + cell * n + GAP * n + BOTTOM;
  const ctx = setupCanvas(canvas, width, height);
  const vals = objs.map((o) => {
    const c = data.cols[fKey(o.name)], p = data.paretoCols[fKey(o.name)];
    const v = Float64Array.from(rows, (i) => c[i] * o.scale);
    const pv = Float64Array.from(paretoRows, (r) => p[r] * o.scale);
    return { v, pv, range: extent([...v, ...pv]) };
  });
  const feasible = Uint8Array.from(rows, (i) => data.cols.feasible[i]);
  ctx.font = "10px system-ui, sans-serif";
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
        ctx.textAlign = "center";
        ctx.fillText(objs[xi].compact, x0 + cell / 2, y0 + cell + 26);
        ctx.textAlign = "left"; ctx.fillText(tickLabel(X.range[0]), x0, y0 + cell + 12);
        ctx.textAlign = "right"; ctx.fillText(tickLabel(X.range[1]), x0 + cell, y0 + cell + 12);
      }
      if (col === 0) {
        ctx.save(); ctx.translate(LEFT - 30, y0 + cell / 2); ctx.rotate(-Math.PI / 2); ctx.textAlign = "center";
        ctx.fillText(objs[yi].compact, 0, 0); ctx.restore();
        ctx.textAlign = "right";
        ctx.fillText(tickLabel(Y.range[1]), LEFT - 4, y0 + 9); ctx.fillText(tickLabel(Y.range[0]), LEFT - 4, y0 + cell);
      }
    }
  }
  node.dataset.points = String(rows.length);
  return Promise.resolve();
}
