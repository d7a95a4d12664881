// The What-if panel of the design page: what a tighter (or looser) tolerance buys. The user
// lists tolerance scales, a pattern (mounts.LHM.k0, mounts.*.k0, point_masses.powertrain, **)
// and a factor each, or takes a one-click "halve" of a factor the Sensitivity panel ranks on
// top; a what-if job of this design (POST /api/studies/{id}/what-if, polled until a worker has
// computed it; docs/sensitivity.md) then gives MEAN and STDV of every metric before and after,
// on the same draws, with their 95 % intervals, shown as a table in display units (units.js).
import { api } from "../api.js";
import { $, el } from "../dom.js";
import { fmt, objectiveInfo, withUnit } from "../units.js";
import { jobStateText, runJob } from "./job.js";
import { RANKED_EVENT } from "./sensitivity.js";

const DEFAULT_SCALE = 0.5;
const MAX_SCALE = 100; // app/api/routes/sensitivity.py MAX_SCALE
const SAMPLES = [1024, 4096, 16384];
const STATS = [
  { key: "mean", label: "MEAN" },
  { key: "std", label: "STDV" },
];

// The patterns a study's scatter offers (its mountopt.study/1 spec): each tolerance as written,
// the same on each mount of the system, each point mass and its parts, and everything.
export function tolerancePatterns(spec) {
  const u = spec?.uncertainty || {};
  const mounts = (spec?.system?.mounts || []).map((m) => m.name).filter(Boolean);
  const out = [];
  for (const p of u.parameters || []) {
    if (!p.match) continue;
    out.push(p.match);
    if (p.match.startsWith("mounts.*.")) out.push(...mounts.map((name) => p.match.replace("*", name)));
  }
  for (const pm of u.point_masses || []) {
    out.push(`point_masses.${pm.body}`, `point_masses.${pm.body}.mass`, `point_masses.${pm.body}.position`);
  }
  out.push("**");
  return [...new Set(out)];
}

// "9.831 [9.818, 9.847]" of a {value, low, high} in display units (×scale).
function withInterval(t, scale, signed = false) {
  const v = (x) => (Number.isFinite(x) ? x * scale : x);
  const sign = (x) => (signed && Number.isFinite(x) && x > 0 ? "+" : "");
  const show = (x) => `${sign(v(x))}${fmt(v(x), 4)}`;
  return [el("span", { class: "value" }, show(t.value)), " ", el("span", { class: "interval hint" }, `[${show(t.low)}, ${show(t.high)}]`)];
}

function percent(change, before) {
  if (!Number.isFinite(change) || !Number.isFinite(before) || before === 0) return "–";
  const p = (100 * change) / Math.abs(before);
  return `${p > 0 ? "+" : ""}${p.toFixed(1)} %`;
}

// The before/after table of a what-if.json document: per metric a MEAN and a STDV row.
export function whatIfTable(doc) {
  const conf = doc.bootstrap?.conf_level ? `${Math.round(doc.bootstrap.conf_level * 100)} %` : "95 %";
  const head = el("tr", {},
    el("th", { class: "text", scope: "col" }, "Metric"),
    el("th", { class: "text", scope: "col" }, "Statistic"),
    el("th", { scope: "col" }, "Before", el("span", { class: "unit" }, `${conf} interval`)),
    el("th", { scope: "col" }, "After", el("span", { class: "unit" }, `${conf} interval`)),
    el("th", { scope: "col" }, "Change", el("span", { class: "unit" }, "after − before")),
    el("th", { scope: "col" }, "Change", el("span", { class: "unit" }, "of before")));
  const rows = [];
  for (const m of doc.metrics) {
    const info = objectiveInfo(m.metric);
    STATS.forEach(({ key, label }, i) => {
      const s = m[key];
      rows.push(el("tr", { dataset: { metric: m.metric, stat: key, before: String(s.before.value), after: String(s.after.value) } },
        i === 0 ? el("th", { class: "text", scope: "rowgroup", rowspan: String(STATS.length) }, withUnit(info)) : null,
        el("td", { class: "text" }, label),
        el("td", {}, withInterval(s.before, info.scale)),
        el("td", {}, withInterval(s.after, info.scale)),
        el("td", { class: "change" }, withInterval(s.change, info.scale, true)),
        el("td", { class: "percent" }, percent(s.change.value, s.before.value))));
    });
  }
  const scales = (doc.scales || []).map((s) => `${s.match} × ${s.scale}`).join(", ");
  const caption = el("caption", { class: "hint", style: "caption-side: bottom; text-align: left; padding-top: 6px" },
    `Scaled: ${scales || "nothing"} (${Object.keys(doc.scaled_parameters || {}).length} parameters). `
    + `${Number(doc.samples).toLocaleString("en")} draws (${doc.sampling}), the same before and after; seed ${doc.seed}; `
    + `intervals: paired bootstrap, ${Number(doc.bootstrap?.resamples ?? 0).toLocaleString("en")} resamples. `
    + `${Number(doc.elapsed_s).toFixed(1)} s on the worker.`);
  return el("table", { class: "data what-if-table" }, caption, el("thead", {}, head), el("tbody", {}, rows));
}

// One scale row: a pattern (with the study's patterns offered) and a factor.
function scaleRow(pattern = "", scale = DEFAULT_SCALE) {
  const row = el("div", { class: "toolbar what-if-row" },
    el("label", {}, "Tolerance ",
      el("input", { type: "text", class: "what-if-pattern", list: "what-if-patterns", value: pattern, placeholder: "mounts.LHM.k0", size: "28", spellcheck: "false" })),
    el("label", {}, "× ",
      el("input", { type: "number", class: "what-if-scale", min: "0", max: String(MAX_SCALE), step: "0.05", value: String(scale), style: "width:6em" })),
    el("button", { type: "button", class: "secondary what-if-remove", title: "remove this row" }, "Remove"));
  row.querySelector(".what-if-remove").addEventListener("click", () => row.remove());
  return row;
}

// Wire the panel; ``design`` is "nominal" or a Pareto design's k.
export function setupWhatIf(studyId, design) {
  const panel = $("#what-if");
  panel.hidden = false;
  const rows = el("div", { id: "what-if-rows" }, scaleRow("mounts.*.k0"));
  const patterns = el("datalist", { id: "what-if-patterns" });
  const halve = el("div", { id: "what-if-halve", class: "toolbar", hidden: true });
  const samples = el("select", { id: "what-if-samples" },
    SAMPLES.map((n) => el("option", { value: String(n) }, n.toLocaleString("en"))));
  const run = el("button", { type: "button", id: "what-if-run", title: "MEAN and STDV of this design's metrics with these tolerances scaled, before and after (POST /api/studies/{id}/what-if, a few seconds on a worker)" }, "Compute what-if");
  const add = el("button", { type: "button", id: "what-if-add", class: "secondary" }, "Add a tolerance");
  const error = el("p", { id: "what-if-error", class: "page-error", role: "alert", hidden: true });
  const status = el("p", { id: "what-if-status", class: "hint", role: "status", "aria-live": "polite" });
  const result = el("div", { id: "what-if-result", class: "scroll-x" });
  panel.append(
    el("p", { class: "hint" }, "Scale tolerances by a factor (0.5 halves one, 0 removes it, 1 leaves it) and see what MEAN and STDV of every metric become, on the same random draws. "
      + "A pattern names a tolerance as the study writes it (mounts.*.k0), one mount's (mounts.LHM.k0), one scattered value (mounts.LHM.k0[2]), a point mass (point_masses.powertrain) or all (**); a later row overrides an earlier one."),
    rows, patterns, halve,
    el("div", { class: "toolbar" }, add, el("label", { for: "what-if-samples" }, "Draws ", samples), run),
    error, status, result);
  add.addEventListener("click", () => rows.append(scaleRow()));

  api.spec(studyId).then((spec) => {
    patterns.replaceChildren(...tolerancePatterns(spec).map((p) => el("option", { value: p })));
  }).catch(() => {}); // only suggestions: typing a pattern works without them

  const scales = () => [...rows.querySelectorAll(".what-if-row")].map((row) => ({
    row, pattern: row.querySelector(".what-if-pattern").value.trim(), scale: row.querySelector(".what-if-scale").valueAsNumber,
  }));

  // Mark the rows the API named (scales.PATTERN) as invalid.
  const markInvalid = (items, paths) => {
    for (const { row, pattern } of items) {
      const bad = paths.includes(`scales.${pattern}`);
      row.querySelectorAll("input").forEach((input) => (bad ? input.setAttribute("aria-invalid", "true") : input.removeAttribute("aria-invalid")));
    }
  };

  const showError = (text) => {
    error.textContent = text;
    error.hidden = false;
    panel.dataset.state = "error";
  };

  const compute = async () => {
    const items = scales();
    error.hidden = true;
    markInvalid(items, []);
    if (!items.length) return showError("Add a tolerance to scale first.");
    const wrong = items.findIndex((s) => !s.pattern || !Number.isFinite(s.scale) || s.scale < 0 || s.scale > MAX_SCALE);
    if (wrong >= 0) {
      const s = items[wrong];
      markInvalid(items, [`scales.${s.pattern}`]);
      return showError(`Row ${wrong + 1}: ${!s.pattern ? "give a tolerance pattern" : `the factor must be a number from 0 to ${MAX_SCALE}`}.`);
    }
    const body = { design, scales: Object.fromEntries(items.map((s) => [s.pattern, s.scale])), samples: Number(samples.value) };
    run.disabled = true;
    halve.querySelectorAll("button").forEach((b) => (b.disabled = true));
    run.textContent = "computing…";
    panel.dataset.state = "submitting";
    const started = performance.now();
    const onState = (job) => {
      panel.dataset.state = job.status === "queued" ? "queued" : "running";
      status.textContent = `What-if ${jobStateText(job, (performance.now() - started) / 1000)}`;
    };
    try {
      const doc = await runJob(`/api/studies/${studyId}/what-if`, body, onState);
      result.replaceChildren(whatIfTable(doc));
      status.textContent = "";
      panel.dataset.state = "done";
    } catch (e) {
      status.textContent = "";
      markInvalid(items, (e.items || []).map((i) => i.path));
      showError(`Could not compute the what-if: ${e.message}.`);
    } finally {
      run.disabled = false;
      halve.querySelectorAll("button").forEach((b) => (b.disabled = false));
      run.textContent = "Compute what-if";
    }
  };
  run.addEventListener("click", compute);

  // "Halve X": the factors the Sensitivity panel ranks on top for its chosen metric.
  document.addEventListener(RANKED_EVENT, (event) => {
    const { metric, names } = event.detail;
    halve.replaceChildren(el("span", { class: "hint" }, `Largest ST for ${metric}:`), ...names.map((name) => {
      const button = el("button", { type: "button", class: "secondary what-if-halve", dataset: { pattern: name }, title: `scale ${name} by 0.5 and compute` }, `Halve ${name}`);
      button.disabled = run.disabled;
      button.addEventListener("click", () => {
        const existing = scales().find((s) => s.pattern === name);
        if (existing) existing.row.querySelector(".what-if-scale").value = "0.5";
        else rows.append(scaleRow(name, 0.5));
        compute();
      });
      return button;
    }));
    halve.hidden = !names.length;
  });
}
