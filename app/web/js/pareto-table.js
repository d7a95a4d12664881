// The sortable table of the Pareto designs. Header buttons sort (Enter/Space work, as
// they are buttons); "compare" checkboxes pick designs for the compare page (at most
// `limit()` of them: the page's room left beside the designs picked on the scatter).
// Hovering a row reports its design (onHover), and mark(k) marks the row of a design
// hovered in the scatter (class "hovered"), scrolling the table to it if it is out of sight.
import { el } from "./dom.js";
import { paretoDesignQuery } from "./study-data.js";
import { MAX_COMPARED } from "./compare/refs.js";
import { fmt } from "./units.js";

export class ParetoTable {
  constructor(table, { studyId, onCompareChange, onHover = () => {}, limit = () => MAX_COMPARED }) {
    this.table = table;
    this.studyId = studyId;
    this.onCompareChange = onCompareChange;
    this.onHover = onHover;
    this.limit = limit;
    this.marked = null;
    this.sort = { key: "k", dir: 1 };
    this.chosen = [];
  }

  // The table's columns in order. `get` is the value shown (display units, also the sort
  // key), `raw` the stored (SI) value, `path` its name in the API and the server's CSV,
  // `label` its display name (units.js, as the menus and tooltips name it).
  columns(data) {
    const cols = [{ key: "k", label: "Design", unit: "", path: "k", scale: 1, raw: (d) => d.k, get: (d) => d.k, text: true },
      { key: "feasible", label: "Feasible", unit: "", path: "feasible", scale: 1, raw: (d) => (d.feasible ? 1 : 0),
        get: (d) => (d.feasible ? 1 : 0), shown: (d) => (d.feasible ? "yes" : "no"), text: true }];
    const add = (key, label, info, path, raw) => cols.push({ key, label, unit: info.unit, siUnit: info.siUnit, path, scale: info.scale, raw,
      get: (d) => raw(d) * info.scale });
    for (const o of data.objectives) add(`f:${o.name}`, o.label, o, o.name, (d) => num(d.objectives[o.name]));
    for (const o of data.objectives) add(`r:${o.name}`, `${o.label} (re-eval.)`, o, `reevaluated:${o.name}`, (d) => num(d.reevaluated?.[o.name]));
    for (const v of data.variables) add(`x:${v.name}`, v.label, v, v.name, (d) => num(d.x[v.name]));
    return cols;
  }

  // The designs of `paretoRows` in the table's order (its sort column and direction).
  sorted(data, paretoRows, cols = this.columns(data)) {
    const col = cols.find((c) => c.key === this.sort.key) || cols[0];
    const designs = paretoRows.map((r) => data.pareto.designs[r]);
    designs.sort((a, b) => {
      const va = col.get(a), vb = col.get(b);
      if (!Number.isFinite(va)) return 1;
      if (!Number.isFinite(vb)) return -1;
      return (va - vb) * this.sort.dir;
    });
    return designs;
  }

  // What the table shows now: its columns and its rows (brushed, sorted), for the export.
  shown() {
    if (!this.data) return { columns: [], designs: [] };
    const columns = this.columns(this.data);
    return { columns, designs: this.sorted(this.data, this.rows, columns) };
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
    const designs = this.sorted(data, paretoRows, cols);
    const head = el("tr", {}, el("th", { class: "text", scope: "col" }, "Compare"),
      ...cols.map((c) => {
        const sorted = c.key === this.sort.key;
        return el("th", { scope: "col", class: c.text ? "text" : "", "aria-sort": sorted ? (this.sort.dir > 0 ? "ascending" : "descending") : "none" },
          el("button", { type: "button", class: "sort", dataset: { key: c.key }, "aria-label": `Sort by ${c.label}`,
            title: c.text ? undefined : `${headerText(c)}: ${c.path} in the API and the stored CSV`, onclick: () => this.sortBy(c.key) },
          c.label, sorted ? (this.sort.dir > 0 ? " ▲" : " ▼") : ""), c.unit && c.unit !== "–" ? el("span", { class: "unit" }, c.unit) : "");
      }));
    const body = designs.map((d) => el("tr", { dataset: { k: String(d.k) },
      onmouseenter: () => this.onHover(d.k), onmouseleave: () => this.onHover(null) },
      el("td", { class: "text" }, el("input", { type: "checkbox", "aria-label": `compare design ${d.k}`, checked: this.chosen.includes(d.k),
        onchange: (ev) => this.toggle(d.k, ev.target.checked) })),
      el("td", { class: "text" }, el("a", { href: `/design.html?study=${this.studyId}&${paretoDesignQuery(data.pareto, d.k)}` }, `#${d.k}`)),
      el("td", { class: "text" }, el("span", { class: `badge ${d.feasible ? "feasible" : "infeasible"}` }, d.feasible ? "yes" : "no")),
      ...cols.slice(2).map((c) => el("td", {}, fmt(c.get(d), 4)))));
    this.table.replaceChildren(el("thead", {}, head), el("tbody", {}, body));
    if (this.marked !== null) this.mark(this.marked, false);
  }

  // Mark the row of design k (null: none). The table's own scroll box follows the row if
  // it is out of sight there; the page does not scroll (the pointer stays on the chart).
  mark(k, scroll = true) {
    this.marked = k;
    for (const tr of this.table.querySelectorAll("tbody tr.hovered")) {
      tr.classList.remove("hovered");
      tr.style.background = "";
    }
    const row = k === null ? null : this.table.querySelector(`tbody tr[data-k="${k}"]`);
    if (!row) return;
    row.classList.add("hovered");
    row.style.background = "var(--accent-weak)"; // as a row under the pointer (viewer.css)
    const box = this.table.closest(".scroll");
    if (!scroll || !box) return;
    const b = box.getBoundingClientRect(), r = row.getBoundingClientRect();
    const head = this.table.tHead?.getBoundingClientRect().height ?? 0; // the header stays on top
    if (r.top < b.top + head) box.scrollTop -= b.top + head - r.top;
    else if (r.bottom > b.bottom) box.scrollTop += r.bottom - b.bottom;
  }

  sortBy(key) {
    this.sort = this.sort.key === key ? { key, dir: -this.sort.dir } : { key, dir: 1 };
    this.draw(this.data, this.rows);
    this.table.querySelector(`th button[data-key="${CSS.escape(key)}"]`)?.focus();
  }

  toggle(k, on) {
    this.chosen = this.chosen.filter((x) => x !== k);
    if (on) this.chosen.push(k);
    while (this.chosen.length > Math.max(0, this.limit())) this.chosen.shift();
    this.table.querySelectorAll("tbody input[type=checkbox]").forEach((box) => {
      box.checked = this.chosen.includes(Number(box.closest("tr").dataset.k));
    });
    this.onCompareChange(this.chosen);
  }
}

const num = (v) => (typeof v === "number" ? v : NaN);

// A column's header as text: its label and, if it has one, its unit in brackets
// ("TRA decoupling index MEAN [–]", "LHM k0 u [N/mm]"); the table shows the same two, the unit under the label.
export function headerText(col, unit = col.unit) {
  return unit ? `${col.label} [${unit}]` : col.label;
}
