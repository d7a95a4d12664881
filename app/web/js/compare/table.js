// The comparison's table: the design page's key figures (objectives, modes, TRA, statics and
// the design variables, in display units) with one column per design, headed by its colour
// (the charts' legend), a link to its own page and, given onRemove, a button that takes it out
// of the comparison (onRemove(ref)).
import { el } from "../dom.js";
import { designColor } from "../charts/palette.js";
import { summaryTable } from "../design/summary.js";
import { designUrl } from "./refs.js";

export function compareTable(studyId, designs, objectiveNames, constraint, onRemove = null) {
  const table = summaryTable(designs, objectiveNames, constraint);
  table.classList.add("compare-table");
  // beside several designs nearly every row differs: the design page's highlight says nothing here
  for (const row of table.querySelectorAll("tr.differs")) row.classList.remove("differs");
  const heads = table.querySelectorAll("thead th");
  designs.forEach((d, n) => {
    const th = heads[n + 1];
    th.dataset.design = d.title;
    const parts = [el("span", { class: "swatch", style: `background:${designColor(n)}`, "aria-hidden": "true" }),
      el("a", { href: designUrl(studyId, d.ref), title: `${d.title}: its own page` }, d.title)];
    if (onRemove) {
      parts.push(el("button", { type: "button", class: "remove-design", "aria-label": `Remove ${d.title} from the comparison`,
        title: `Remove ${d.title} from the comparison`, onclick: () => onRemove(d.ref) }, "×"));
    }
    th.replaceChildren(...parts);
  });
  return table;
}
