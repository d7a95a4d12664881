// The studies page: the list with live status (polled) and the submit form.
import { api } from "./api.js";
import { $, el, setStatus } from "./dom.js";
import { fmt } from "./units.js";
import { initSubmitForm } from "./submit-form.js";

const ACTIVE = new Set(["queued", "running"]);
const FAST_POLL_MS = 2000;
const SLOW_POLL_MS = 15000;
let timer = null;

function progressCell(s) {
  const pct = Math.round((s.progress || 0) * 100);
  const bar = el("progress", { max: "100", value: String(pct), "aria-label": `study ${s.id} progress` });
  return el("td", { class: "text" }, bar, ` ${s.generations_done}/${s.generations_total} gen · ${pct} %`);
}

function actions(s) {
  const td = el("td", { class: "text" }, el("a", { href: `/study.html?id=${s.id}` }, "Open"));
  if (ACTIVE.has(s.status) && !s.cancel_requested) {
    td.append(" ", el("button", {
      type: "button", class: "secondary", "aria-label": `Cancel study ${s.id}`,
      onclick: async (ev) => {
        ev.target.disabled = true;
        try { await api.cancel(s.id); } catch (e) { setStatus($("#list-status"), e.message, "errors"); }
        refresh();
      },
    }, "Cancel"));
  }
  return td;
}

function row(s) {
  const tr = el("tr", { dataset: { id: String(s.id), status: s.status } },
    el("td", {}, String(s.id)),
    el("td", { class: "text name" }, el("a", { href: `/study.html?id=${s.id}` }, s.name)),
    el("td", { class: "text" }, el("span", { class: `badge ${s.status}` }, s.status),
      s.cancel_requested && s.status === "running" ? " (cancelling)" : "",
      s.error ? el("div", { class: "hint", title: s.error }, s.error.slice(0, 80)) : ""),
    progressCell(s),
    el("td", {}, s.hypervolume === null ? "–" : fmt(s.hypervolume, 3)),
    el("td", {}, String(s.n_evals)),
    el("td", { class: "text" }, new Date(s.created_at).toLocaleString("en-GB")),
    actions(s));
  return tr;
}

export async function refresh() {
  clearTimeout(timer);
  const status = $("#list-status");
  let active = false;
  try {
    const page = await api.studies(200);
    const body = $("#studies tbody");
    body.replaceChildren(...page.items.map(row));
    if (!page.items.length) body.append(el("tr", {}, el("td", { colspan: "8", class: "text" }, "No studies yet: submit one below.")));
    active = page.items.some((s) => ACTIVE.has(s.status));
    setStatus(status, `${page.total} stud${page.total === 1 ? "y" : "ies"}${active ? " · updating every 2 s" : ""} · ${new Date().toLocaleTimeString("en-GB")}`);
  } catch (e) {
    setStatus(status, `Could not load the studies: ${e.message}`, "errors");
  }
  timer = setTimeout(refresh, active ? FAST_POLL_MS : SLOW_POLL_MS);
  document.body.dataset.ready = "1";
}

$("#refresh").addEventListener("click", refresh);
initSubmitForm({ onCreated: refresh });
refresh();
