// The sortable table of the Pareto designs. Header buttons sort (Enter/Space work, as
// they are buttons); "compare" checkboxes pick two designs for the side-by-side view.
import { el } from "./dom.js";
import { paretoDesignQuery } from "./study-data.js";
import { fmt } from "./units.js";

export class ParetoTable {
  constructor(table, { studyId, onCompareChange }) {
    this.table = table;
    this.studyId = studyId;
    this.onCompareChange = onCompareChange;
    this.sort = { key: "k", dir: 1 };
    this.chosen = [];
  }

  columns(data) {
    const cols = [{ key: "k", label: "Design", unit: "", get: (d) => d.k, text: true },
      { key: "feasible", label: "Feasible", unit: "", get: (d) => (d.feasible ? 1 : 0), text: true }];
    for (const o of data.objectives) cols.push({ key: `f:${o.name}`, label: o.short, unit: o.unit, get: (d) => num(d.objectives[o.name]) * o.scale });
    for (const o of data.objectives) {
      cols.push({ key: `r:${o.name}`, label: `${o.short} (re-eval.)`, unit: o.unit, get: (d) => num(d.reevaluated?.[o.name]) * o.scale });
    }
    for (const v of data.variables) cols.push({ key: `x:${v.name}`, label: v.short, unit: v.unit, get: (d) => num(d.x[v.name]) * v.scale });
    return cols;
  }

  draw(data, paretoRows) {
    this.data = data;
    this.rows = paretoRows;
    // a running study's new front may no longer hold a design chosen for comparison
    const present = new Set(data.pareto.designs.map((d) => d.k));
    if (this.chosen.some((k) => !present.has(k))) {
      this.chosen = this.chosen.filter((k) => present.has(k));
      this.onCompareChange(this.chosen);
    }
    const cols = this.columns(data);
    const col = cols.find((c) => c.key === this.sort.key) || cols[0];
    const designs = paretoRows.map((r) => data.pareto.designs[r]);
    designs.sort((a, b) => {
      const va = col.get(a), vb = col.get(b);
      if (!Number.isFinite(va)) return 1;
      if (!Number.isFinite(vb)) return -1;
      return (va - vb) * this.sort.dir;
    });
    const head = el("tr", {}, el("th", { class: "text", scope: "col" }, "Compare"),
      ...cols.map((c) => {
        const sorted = c.key === this.sort.key;
        return el("th", { scope: "col", class: c.text ? "text" : "", "aria-sort": sorted ? (this.sort.dir > 0 ? "ascending" : "descending") : "none" },
          el("button", { type: "button", class: "sort", dataset: { key: c.key }, "aria-label": `Sort by ${c.label}`,
            onclick: () => this.sortBy(c.key) },
          c.label, sorted ? (this.sort.dir > 0 ? " ▲" : " ▼") : ""), c.unit && c.unit !== "–" ? el("span", { class: "unit" }, c.unit) : "");
      }));
    const body = designs.map((d) => el("tr", { dataset: { k: String(d.k) } },
      el("td", { class: "text" }, el("input", { type: "checkbox", "aria-label": `compare design ${d.k}`, checked: this.chosen.includes(d.k),
        onchange: (ev) => this.toggle(d.k, ev.target.checked) })),
      el("td", { class: "text" }, el("a", { href: `/design.html?study=${this.studyId}&${paretoDesignQuery(data.pareto, d.k)}` }, `#${d.k}`)),
      el("td", { class: "text" }, el("span", { class: `badge ${d.feasible ? "feasible" : "infeasible"}` }, d.feasible ? "yes" : "no")),
      ...cols.slice(2).map((c) => el("td", {}, fmt(c.get(d), 4)))));
    this.table.replaceChildren(el("thead", {}, head), el("tbody", {}, body));
  }

  sortBy(key) {
    this.sort = this.sort.key === key ? { key, dir: -this.sort.dir } : { key, dir: 1 };
    this.draw(this.data, this.rows);
    this.table.querySelector(`th button[data-key="${CSS.escape(key)}"]`)?.focus();
  }

  toggle(k, on) {
    this.chosen = this.chosen.filter((x) => x !== k);
    if (on) this.chosen.push(k);
    while (this.chosen.length > 2) this.chosen.shift();
    this.table.querySelectorAll("tbody input[type=checkbox]").forEach((box) => {
      box.checked = this.chosen.includes(Number(box.closest("tr").dataset.k));
    });
    this.onCompareChange(this.chosen);
  }
}

const num = (v) => (typeof v === "number" ? v : NaN);
