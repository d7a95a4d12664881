// The study page's CSV export, made in the browser from what the Pareto table shows: its
// rows (brushed, sorted, optionally only the designs ticked for compare) and its columns in
// its order. In display units (mm, N/mm, mJ ...) with the table's labels and units as the
// header, or in SI with the stored paths as the header. Full precision: the scaled value
// as JavaScript writes a number, not the table's rounded text.
// The units and their SI counterparts are units.js's, carried by each column.
import { headerText } from "./pareto-table.js";

// The stored unit of a column (units.js siUnit: m, N/m, J where mm, N/mm, mJ are shown).
export const siUnit = (col) => col.siUnit ?? col.unit;

// The CSV text (RFC 4180: comma-separated, CRLF, quoted where needed) of `designs` in
// `columns` (ParetoTable.columns); a missing or non-finite value is an empty cell.
export function paretoCsv(columns, designs, { si = false } = {}) {
  const head = columns.map((c) => (si ? headerText({ label: c.path }, siUnit(c)) : headerText(c)));
  const cell = (c, d) => {
    if (c.shown && !si) return c.shown(d);
    const v = si ? c.raw(d) : c.get(d);
    return Number.isFinite(v) ? String(v) : "";
  };
  const lines = [head, ...designs.map((d) => columns.map((c) => cell(c, d)))];
  return lines.map((row) => row.map(quote).join(",")).join("\r\n") + "\r\n";
}

function quote(text) {
  const s = String(text);
  return /[",\r\n]/.test(s) ? `"${s.replace(/"/g, '""')}"` : s;
}

// Hand `text` to the browser as a file download (a Blob behind an object URL).
export function download(filename, text, type = "text/csv;charset=utf-8") {
  const url = URL.createObjectURL(new Blob([text], { type }));
  const link = Object.assign(document.createElement("a"), { href: url, download: filename });
  document.body.append(link);
  link.click();
  link.remove();
  setTimeout(() => URL.revokeObjectURL(url), 60_000);
}
