// The Sensitivity panel of the design page: a sensitivity job of this design
// (POST /api/studies/{id}/sensitivity, polled until a worker has computed it;
// docs/sensitivity.md), drawn per metric as a ranked horizontal bar chart of the Sobol'
// indices S1 and ST with their bootstrap intervals as error bars, at one level (group by
// default; parameter and tolerance if the document has them). Each drawing announces the
// top-ranked factors (RANKED_EVENT) for the What-if panel's "halve" buttons.
import { $, el, PLOT_CONFIG, baseLayout } from "../dom.js";
import { drawPlot } from "../charts/plot.js";
import { objectiveInfo, withUnit } from "../units.js";
import { jobStateText, runJob } from "./job.js";

// On document: detail {metric (its display name), level, names: the top factors, largest ST first}.
export const RANKED_EVENT = "mountopt:sensitivity-ranked";
const TOP = 3;

const LEVELS = [
  { key: "group", label: "group (a tolerance on one mount)" },
  { key: "tolerance", label: "tolerance (as written in the study)" },
  { key: "parameter", label: "parameter (each scattered scalar)" },
];
const COLORS = { S1: "#1f5fbf", ST: "#d7263d" };

// {names, S1, S1_conf, ST, ST_conf} of a metric entry at a level, or null if it lacks it.
export function levelBlock(entry, level) {
  if (level === "parameter") {
    return Array.isArray(entry.parameters)
      ? { names: entry.parameters, S1: entry.S1, S1_conf: entry.S1_conf, ST: entry.ST, ST_conf: entry.ST_conf } : null;
  }
  const block = entry[`${level}s`];
  return block && Array.isArray(block.names) ? block : null;
}

// The factors of a level, largest ST first (null last), as rows {name, S1, S1_conf, ST, ST_conf}.
export function rankedRows(block) {
  const rows = block.names.map((name, i) => ({ name, S1: block.S1[i], S1_conf: block.S1_conf[i], ST: block.ST[i], ST_conf: block.ST_conf[i] }));
  const key = (r) => (Number.isFinite(r.ST) ? r.ST : -Infinity);
  return rows.sort((a, b) => key(b) - key(a));
}

export function metricLabel(entry) {
  const info = objectiveInfo(entry.metric);
  return withUnit(info);
}

export function drawSensitivity(node, doc, metricIndex, level) {
  const entry = doc.metrics[metricIndex];
  const block = levelBlock(entry, level);
  if (!block) {
    node.replaceChildren(document.createTextNode(`No ${level} level in this result.`));
    return Promise.resolve();
  }
  // Plotly draws the first category at the bottom: reversed so the largest ST is on top.
  const rows = rankedRows(block).reverse();
  const names = rows.map((r) => r.name);
  const value = (v) => (Number.isFinite(v) ? v : null);
  const traces = ["S1", "ST"].map((key) => ({
    type: "bar", orientation: "h", name: key === "S1" ? "S1 (first order: alone)" : "ST (total: with interactions)",
    y: names, x: rows.map((r) => value(r[key])), marker: { color: COLORS[key] },
    error_x: { type: "data", array: rows.map((r) => value(r[`${key}_conf`]) ?? 0), visible: true, color: "#444", thickness: 1 },
    hovertemplate: `%{y}<br>${key} %{x:.3f} ± %{error_x.array:.3f}<extra></extra>`,
  }));
  const conf = doc.method?.conf_level ? `${Math.round(doc.method.conf_level * 100)} %` : "95 %";
  const layout = baseLayout({
    barmode: "group", height: Math.max(260, 60 + 34 * rows.length),
    margin: { l: 220, r: 20, t: 30, b: 50 },
    xaxis: { title: { text: `Sobol' index (share of the variance of ${metricLabel(entry)}); bars: ${conf} intervals` }, zeroline: true },
    yaxis: { automargin: true, type: "category" },
  });
  return drawPlot(node, traces, layout, PLOT_CONFIG);
}

function summary(doc, entry) {
  const s = doc.samples || {};
  const parts = [`${metricLabel(entry)}: mean ${Number(entry.mean).toPrecision(4)}, std ${Number(entry.std).toPrecision(4)}`];
  if (entry.constant) parts.push("constant over the samples: no variance to share out");
  parts.push(`${(s.base ?? 0).toLocaleString("en")} base samples, ${(s.systems ?? 0).toLocaleString("en")} systems evaluated`
    + `${s.failed ? ` (${s.failed.toLocaleString("en")} failed)` : ""}, ${Number(doc.elapsed_s).toFixed(1)} s`);
  return parts.join(" · ");
}

// Wire the panel: the button, the metric and level menus, the chart, the error line.
// ``design`` is "nominal" or a Pareto design's k.
export function setupSensitivity(studyId, design) {
  const panel = $("#sensitivity");
  const button = $("#sensitivity-run");
  const metricMenu = $("#sensitivity-metric");
  const levelMenu = $("#sensitivity-level");
  const chart = $("#sensitivity-chart");
  const status = $("#sensitivity-status");
  const error = $("#sensitivity-error");
  panel.hidden = false;
  let doc = null;
  const redraw = () => {
    if (!doc) return Promise.resolve();
    const k = Number(metricMenu.value);
    status.textContent = summary(doc, doc.metrics[k]);
    const block = levelBlock(doc.metrics[k], levelMenu.value);
    if (block) {
      const names = rankedRows(block).filter((r) => Number.isFinite(r.ST)).slice(0, TOP).map((r) => r.name);
      const detail = { metric: metricLabel(doc.metrics[k]), level: levelMenu.value, names };
      document.dispatchEvent(new CustomEvent(RANKED_EVENT, { detail }));
    }
    return drawSensitivity(chart, doc, k, levelMenu.value);
  };
  metricMenu.addEventListener("change", redraw);
  levelMenu.addEventListener("change", redraw);
  button.addEventListener("click", async () => {
    const label = button.textContent;
    button.disabled = true;
    button.textContent = "computing…";
    error.hidden = true;
    panel.dataset.state = "submitting";
    const started = performance.now();
    const onState = (job) => {
      panel.dataset.state = job.status === "queued" ? "queued" : "running";
      status.textContent = `Sensitivity ${jobStateText(job, (performance.now() - started) / 1000)}`;
    };
    try {
      doc = await runJob(`/api/studies/${studyId}/sensitivity`, { design }, onState);
      metricMenu.replaceChildren(...doc.metrics.map((m, i) => el("option", { value: String(i) }, metricLabel(m))));
      const levels = LEVELS.filter((l) => doc.metrics.some((m) => levelBlock(m, l.key)));
      const previous = levelMenu.value;
      levelMenu.replaceChildren(...levels.map((l) => el("option", { value: l.key }, l.label)));
      levelMenu.value = levels.some((l) => l.key === previous) ? previous : (levels.find((l) => l.key === "group") || levels[0]).key;
      metricMenu.disabled = levelMenu.disabled = false;
      await redraw();
      panel.dataset.state = "done";
    } catch (e) {
      status.textContent = "";
      error.textContent = `Could not compute the sensitivity: ${e.message}.`;
      error.hidden = false;
      panel.dataset.state = "error";
    } finally {
      button.disabled = false;
      button.textContent = label;
    }
  });
}
