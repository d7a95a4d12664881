// The studies page: the list with live status (polled) and the submit form.
import { api } from "./api.js";
import { $, el, setStatus } from "./dom.js";
import { fmt } from "./units.js";
import { initSubmitForm } from "./submit-form.js";

const ACTIVE = new Set(["queued", "running"]);
const FAST_POLL_MS = 2000;
const SLOW_POLL_MS = 15000;
let timer = null;

// "45 s", "3 min 05 s", "2 h 10 min": an estimate, so no more precision than that.
export function duration(seconds) {
  const s = Math.max(0, Math.round(seconds));
  if (s < 60) return `${s} s`;
  if (s < 3600) return `${Math.floor(s / 60)} min ${String(s % 60).padStart(2, "0")} s`;
  return `${Math.floor(s / 3600)} h ${String(Math.floor((s % 3600) / 60)).padStart(2, "0")} min`;
}

// A running study with every generation stored is re-evaluating its final front on
// settings.reevaluation_samples fresh samples: no generation, so no percentage or ETA to give.
const reevaluating = (s) => s.status === "running" && s.generations_total > 0
  && s.generations_done >= s.generations_total;

function progressCell(s) {
  if (reevaluating(s)) {
    const busy = el("progress", { max: "100", "aria-label": `study ${s.id} progress: re-evaluating the front` });
    return el("td", { class: "text" }, busy, ` ${s.generations_done}/${s.generations_total} gen · `,
      el("span", { class: "reevaluating", title: "every generation is done; the final Pareto designs are being "
        + "evaluated again on fresh samples (settings.reevaluation_samples) before the study succeeds" },
      "re-evaluating the front"));
  }
  const pct = Math.round((s.progress || 0) * 100);
  const bar = el("progress", { max: "100", value: String(pct), "aria-label": `study ${s.id} progress` });
  // The API estimates from the last generations' pace (running studies only).
  const eta = s.status === "running" && Number.isFinite(s.eta_s)
    ? el("span", { class: "eta", title: "estimated time to completion, from the pace of the last generations" }, ` · ETA ${duration(s.eta_s)}`) : "";
  return el("td", { class: "text" }, bar, ` ${s.generations_done}/${s.generations_total} gen · ${pct} %`, eta);
}

async function deleteStudy(s, button) {
  if (!window.confirm(`Delete study ${s.id} “${s.name}” and all its results? This cannot be undone.`)) return;
  button.disabled = true;
  try {
    await api.deleteStudy(s.id);
  } catch (e) {
    setStatus($("#list-status"), `Could not delete study ${s.id}: ${e.message}`, "errors");
  }
  refresh();
}

function actions(s) {
  const td = el("td", { class: "text" }, el("a", { href: `/study.html?id=${s.id}`, dataset: { focus: `open-${s.id}` } }, "Open"));
  if (ACTIVE.has(s.status) && !s.cancel_requested) {
    td.append(" ", el("button", {
      type: "button", class: "secondary", "aria-label": `Cancel study ${s.id}`, dataset: { focus: `cancel-${s.id}` },
      onclick: async (ev) => {
        ev.target.disabled = true;
        try { await api.cancel(s.id); } catch (e) { setStatus($("#list-status"), e.message, "errors"); }
        refresh();
      },
    }, "Cancel"));
  }
  if (s.status !== "running") {  // a running study is cancelled first: its worker holds it
    td.append(" ", el("button", { type: "button", class: "secondary danger", "aria-label": `Delete study ${s.id}`, dataset: { focus: `delete-${s.id}` },
      onclick: (ev) => deleteStudy(s, ev.target) }, "Delete"));
  }
  return td;
}

function row(s) {
  const tr = el("tr", { dataset: { id: String(s.id), status: s.status } },
    el("td", {}, String(s.id)),
    el("td", { class: "text name" }, el("a", { href: `/study.html?id=${s.id}`, dataset: { focus: `name-${s.id}` } }, s.name)),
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
    // the rows are rebuilt every poll: put the keyboard focus back on the same control
    const focused = body.contains(document.activeElement) ? document.activeElement.dataset.focus : null;
    body.replaceChildren(...page.items.map(row));
    if (!page.items.length) body.append(el("tr", {}, el("td", { colspan: "8", class: "text" }, "No studies yet: submit one below.")));
    if (focused) body.querySelector(`[data-focus="${CSS.escape(focused)}"]`)?.focus();
    active = page.items.some((s) => ACTIVE.has(s.status));
    // the live region changes only with the news (a screen reader announces every change);
    // the time of the last poll sits beside it
    const text = `${page.total} stud${page.total === 1 ? "y" : "ies"}${active ? " · updating every 2 s" : ""}`;
    if (status.textContent !== text || status.className !== "status-line ") setStatus(status, text);
    $("#list-time").textContent = `· ${new Date().toLocaleTimeString("en-GB")}`;
  } catch (e) {
    setStatus(status, `Could not load the studies: ${e.message}`, "errors");
  }
  timer = setTimeout(refresh, active ? FAST_POLL_MS : SLOW_POLL_MS);
  document.body.dataset.ready = "1";
}

$("#refresh").addEventListener("click", refresh);
initSubmitForm({ onCreated: refresh });
refresh();
