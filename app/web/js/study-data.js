// The data of one study as columns: every stored design of every generation (X, F, G,
// feasibility, rank) and the final Pareto designs, plus the brushing filter.
import { objectiveInfo, variableInfo } from "./units.js";

export const fKey = (name) => `f:${name}`;
export const PENALTY = 1e20; // |F| at or above: a failed evaluation's penalty value
export const xKey = (path) => `x:${path}`;

// The design page's address of design k of a /pareto answer: a final front's designs are
// stored as Pareto designs k; a front that is the latest generation's (a study running,
// cancelled or failed) is that generation's population members.
export function paretoDesignQuery(pareto, k) {
  return pareto.source === "final" ? `k=${k}` : `gen=${pareto.generation}&i=${k}`;
}

export class StudyData {
  constructor(study, pareto) {
    this.study = study;
    this.pareto = pareto;
    this.objectives = (pareto.objective_names.length ? pareto.objective_names : study.objective_names).map(objectiveInfo);
    this.variables = (pareto.variable_paths.length ? pareto.variable_paths : study.variable_paths).map(variableInfo);
    this.paretoCols = {};
    const designs = pareto.designs;
    for (const o of this.objectives) this.paretoCols[fKey(o.name)] = Float64Array.from(designs, (d) => num(d.objectives[o.name]));
    for (const v of this.variables) this.paretoCols[xKey(v.name)] = Float64Array.from(designs, (d) => num(d.x[v.name]));
    this.paretoCols.k = Int32Array.from(designs, (d) => d.k);
    this.n = 0;
    this.cols = {};
    this.generationCount = study.history?.length || 0;
  }

  // The stored designs from the viewer's binary columns (GET /viewer/studies/{id}/population).
  setColumns({ layout, buffer }, summaries) {
    const n = layout.n || 0;
    const all = new Float64Array(buffer);
    const column = (c) => all.subarray(c * n, (c + 1) * n);
    const cols = { gen: Int32Array.from(column(0)), idx: Int32Array.from(column(1)),
      feasible: Uint8Array.from(column(2)), rank: Int32Array.from(column(3)) };
    this.objectives.forEach((o, j) => { cols[fKey(o.name)] = j < layout.objectives ? column(4 + j) : new Float64Array(n).fill(NaN); });
    this.variables.forEach((v, j) => { cols[xKey(v.name)] = j < layout.variables ? column(4 + layout.objectives + j) : new Float64Array(n).fill(NaN); });
    this.finish(n, cols, summaries);
  }

  // The same from the JSON generation records (GET /api/studies/{id}/generations).
  setGenerations(generations) {
    let n = 0;
    for (const g of generations) n += g.record?.F?.length || 0;
    const cols = { gen: new Int32Array(n), idx: new Int32Array(n), feasible: new Uint8Array(n), rank: new Int32Array(n) };
    this.objectives.forEach((o) => { cols[fKey(o.name)] = new Float64Array(n); });
    this.variables.forEach((v) => { cols[xKey(v.name)] = new Float64Array(n); });
    const fCols = this.objectives.map((o) => cols[fKey(o.name)]);
    const xCols = this.variables.map((v) => cols[xKey(v.name)]);
    let i = 0;
    for (const g of generations) {
      const { X = [], F = [], G = [], rank = [] } = g.record || {};
      for (let r = 0; r < F.length; r++, i++) {
        cols.gen[i] = g.generation;
        cols.idx[i] = r;
        const f = F[r], x = X[r] || [], c = G[r] || [];
        for (let j = 0; j < fCols.length; j++) fCols[j][i] = num(f[j]);
        for (let j = 0; j < xCols.length; j++) xCols[j][i] = num(x[j]);
        cols.feasible[i] = c.every((v) => v !== null && v <= 0) ? 1 : 0;
        cols.rank[i] = rank[r] ?? -1;
      }
    }
    this.finish(n, cols, generations);
  }

  finish(n, cols, summaries) {
    // Designs whose evaluation failed carry a penalty (1e30-ish) in F: not a value to plot.
    let failed = 0;
    const fcols = this.objectives.map((o) => {
      const c = Float64Array.from(cols[fKey(o.name)]);
      cols[fKey(o.name)] = c;
      return c;
    });
    for (let i = 0; i < n; i++) {
      let bad = false;
      for (const c of fcols) if (Math.abs(c[i]) >= PENALTY) { c[i] = NaN; bad = true; }
      if (bad) failed++;
    }
    this.failed = failed;
    this.n = n;
    this.cols = cols;
    this.summaries = summaries;
    this.findRepeats();
    const gens = new Set(cols.gen);
    this.generationList = [...gens].sort((a, b) => a - b);
    this.generationCount = this.generationList.length;
    this.lastGeneration = this.generationCount ? this.generationList[this.generationCount - 1] : null;
  }

  // A design that survives several generations is stored once per generation: sameAs[i] is
  // the first stored row of the same design variables, livedIn its generations, and onFront
  // marks the stored rows that are a final Pareto design (its diamond stands for them).
  findRepeats() {
    const xs = this.variables.map((v) => this.cols[xKey(v.name)]);
    const keys = Array.from({ length: this.n }, (_, i) => xs.map((col) => col[i]).join(","));
    const first = new Map();
    this.sameAs = new Int32Array(this.n);
    this.livedIn = new Map();
    for (let i = 0; i < this.n; i++) {
      const k = keys[i];
      if (!first.has(k)) { first.set(k, i); this.livedIn.set(i, []); }
      this.sameAs[i] = first.get(k);
      this.livedIn.get(this.sameAs[i]).push(this.cols.gen[i]);
    }
    this.distinctCount = first.size;
    const px = this.variables.map((v) => this.paretoCols[xKey(v.name)]);
    const front = new Set(Array.from({ length: this.pareto.designs.length }, (_, r) => px.map((col) => col[r]).join(",")));
    const final = this.pareto.source === "final";
    this.onFront = Uint8Array.from(keys, (k) => (final && front.has(k) ? 1 : 0));
  }

  // Of the stored rows ``rows``, one per design, and none that a Pareto diamond stands for.
  distinct(rows) {
    const seen = new Set(), out = [];
    for (const i of rows) {
      const same = this.sameAs[i];
      if (this.onFront[i] || seen.has(same)) continue;
      seen.add(same);
      out.push(i);
    }
    return out;
  }

  // "generation 2, design 5 (also in generations 3–5)"
  storedName(i) {
    const gens = [...new Set(this.livedIn.get(this.sameAs[i]) || [])].sort((a, b) => a - b).filter((g) => g !== this.cols.gen[i]);
    const also = gens.length ? ` (also in generation${gens.length > 1 ? "s" : ""} ${gens.join(", ")})` : "";
    return `generation ${this.cols.gen[i]}, design ${this.cols.idx[i]}${also}`;
  }

  // Per generation: best (min over the feasible designs, else over all) and median of each
  // objective, the hypervolume and the feasible share.
  history() {
    const gens = this.generationList || [];
    const pos = new Map(gens.map((g, p) => [g, p]));
    const size = new Array(gens.length).fill(0), feas = new Array(gens.length).fill(0);
    const { gen, feasible } = this.cols;
    for (let i = 0; i < this.n; i++) { const p = pos.get(gen[i]); size[p]++; feas[p] += feasible[i]; }
    const hvBy = new Map((this.summaries || []).map((s) => [s.generation, s.hypervolume]));
    return {
      generation: gens,
      hypervolume: gens.map((g) => hvBy.get(g) ?? null),
      feasibleShare: gens.map((_, p) => (size[p] ? feas[p] / size[p] : null)),
      objectives: this.objectives.map((o) => {
        const col = this.cols[fKey(o.name)];
        const good = gens.map(() => []), any = gens.map(() => []);
        for (let i = 0; i < this.n; i++) {
          const v = col[i];
          if (!Number.isFinite(v)) continue;
          const p = pos.get(gen[i]);
          any[p].push(v);
          if (feasible[i]) good[p].push(v);
        }
        const best = [], median = [];
        gens.forEach((_, p) => {
          const vals = Float64Array.from(good[p].length ? good[p] : any[p]).sort();
          best.push(vals.length ? vals[0] : null);
          median.push(vals.length ? quantile(vals, 0.5) : null);
        });
        return { info: o, best, median };
      }),
    };
  }
}

// A filter from parallel-coordinates brushing: {key: [[lo, hi], ...]} in stored (SI) units.
export class Brush {
  constructor() { this.ranges = new Map(); }
  set(key, ranges) { if (ranges && ranges.length) this.ranges.set(key, ranges); else this.ranges.delete(key); }
  clear() { this.ranges.clear(); }
  get active() { return this.ranges.size > 0; }

  // Indices (0..n-1) of the rows whose columns fall in every brushed range.
  select(cols, n, base = null) {
    const out = [];
    const checks = [...this.ranges].map(([key, ranges]) => [cols[key], ranges]).filter(([c]) => c);
    for (let i = 0; i < n; i++) {
      if (base && !base(i)) continue;
      let ok = true;
      for (const [col, ranges] of checks) {
        const v = col[i];
        if (!ranges.some(([lo, hi]) => v >= lo && v <= hi)) { ok = false; break; }
      }
      if (ok) out.push(i);
    }
    return out;
  }
}

export function num(v) {
  return typeof v === "number" ? v : v === null || v === undefined ? NaN : Number(v);
}

export function quantile(sorted, q) {
  const pos = (sorted.length - 1) * q;
  const lo = Math.floor(pos), hi = Math.ceil(pos);
  return sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo);
}
