// The submit form: load a shipped example or a file, check it, submit it, and show
// the server's 422 errors against their field paths.
import { api, ApiError } from "./api.js";
import { $, el, selectInTextarea, setStatus } from "./dom.js";
import { fieldOffset } from "./json-paths.js";

const FORMAT = "mountopt.study/1";

// Checks that need no server: JSON syntax, the format tag, required sections, bounds.
export function checkLocally(text) {
  const errors = [];
  let doc;
  try {
    doc = JSON.parse(text);
  } catch (e) {
    return { errors: [{ path: "(top level)", msg: `invalid JSON: ${e.message}` }] };
  }
  if (!doc || typeof doc !== "object" || Array.isArray(doc)) {
    return { errors: [{ path: "(top level)", msg: "must be a JSON object" }] };
  }
  if (doc.format !== FORMAT) errors.push({ path: "format", msg: `must be "${FORMAT}"` });
  for (const key of ["system", "design_variables", "objectives"]) {
    if (!(key in doc)) errors.push({ path: key, msg: "field required" });
  }
  (Array.isArray(doc.design_variables) ? doc.design_variables : []).forEach((v, i) => {
    if (typeof v?.path !== "string") errors.push({ path: `design_variables[${i}].path`, msg: "field required" });
    if (typeof v?.lower === "number" && typeof v?.upper === "number" && !(v.lower < v.upper)) {
      errors.push({ path: `design_variables[${i}].upper`, msg: `must be above lower (${v.lower})` });
    }
  });
  return { doc, errors };
}

// Select the field an error names (the key of a member, the start of a list item); an error
// about a missing field selects its parent.
function selectField(textarea, path) {
  let place = null;
  try {
    place = fieldOffset(textarea.value, path);
  } catch (e) {  // the text was edited into no JSON since: nothing to point at
    return;
  }
  if (place) selectInTextarea(textarea, place.from, place.to);
}

function showErrors(items) {
  const list = $("#form-errors");
  const textarea = $("#study-json");
  // a field's path selects it in the editor; "(top level)" names no field to show
  const where = (i) => (i.path.startsWith("(") ? el("code", {}, i.path)
    : el("button", { type: "button", class: "link", title: "show this field in the JSON", onclick: () => selectField(textarea, i.path) },
      el("code", {}, i.path)));
  list.replaceChildren(...items.map((i) => el("li", { dataset: { path: i.path } }, where(i), ": ", i.msg)));
  textarea.setAttribute("aria-invalid", items.length ? "true" : "false");
}

const problems = (n) => `${n} problem${n === 1 ? "" : "s"}`;

// What a refused request says: the server's problems with their fields, or, when no answer
// came (the server is down, the request was cut), that and nothing in the error list.
function showRefusal(status, e, prefix) {
  if (e instanceof ApiError && e.items.length) {
    showErrors(e.items);
    setStatus(status, `${prefix}the server found ${problems(e.items.length)}.`, "errors");
  } else {
    showErrors([]);
    setStatus(status, `${prefix}${e.message}.`, "errors");
  }
}

async function loadExamples() {
  const select = $("#example");
  try {
    const examples = (await api.examples()).filter((e) => e.kind === "study");
    select.replaceChildren(...examples.map((e) => el("option", { value: e.file }, `${e.file} — ${e.name ?? ""}`)));
    if (!examples.length) select.replaceChildren(el("option", { value: "" }, "(no shipped study examples)"));
  } catch (e) {
    select.replaceChildren(el("option", { value: "" }, "(examples unavailable)"));
  }
}

// /?gap=ID: the shipped study on the system a model-gap run updated (nominal + effects[]),
// so the optimisation runs on the model that matches the measured vehicle.
async function loadFromGapRun(id, textarea, status) {
  try {
    const [system, examples] = await Promise.all([api.gapSystem(id), api.examples()]);
    const file = examples.find((e) => e.kind === "study")?.file;
    if (!file) throw new Error("there is no shipped study example to start from");
    const doc = await api.example(file);
    doc.system = system;
    doc.name = `${doc.name || "study"} (system of model-gap run ${id})`;
    textarea.value = JSON.stringify(doc, null, 2);
    showErrors([]);
    const added = (system.effects || []).map((e) => e.type).join(", ") || "no effect";
    setStatus(status, `Loaded ${file} on the system updated by model-gap run ${id} (added: ${added}). Check it and submit.`);
  } catch (e) {
    setStatus(status, `Could not load the system of model-gap run ${id}: ${e.message}`, "errors");
  }
}

export function initSubmitForm({ onCreated }) {
  const form = $("#submit-form");
  const textarea = $("#study-json");
  const status = $("#form-status");
  loadExamples();
  const gapRun = new URLSearchParams(window.location.search).get("gap");
  if (gapRun) loadFromGapRun(gapRun, textarea, status);

  $("#load-example").addEventListener("click", async () => {
    const file = $("#example").value;
    if (!file) return;
    try {
      const doc = await api.example(file);
      textarea.value = JSON.stringify(doc, null, 2);
      showErrors([]);
      setStatus(status, `Loaded ${file}. Edit it (e.g. a smaller algorithm.population) and submit.`);
    } catch (e) {
      setStatus(status, `Could not load ${file}: ${e.message}`, "errors");
    }
  });

  $("#upload").addEventListener("change", async (ev) => {
    const file = ev.target.files?.[0];
    if (!file) return;
    textarea.value = await file.text();
    showErrors([]);
    setStatus(status, `Read ${file.name} (${file.size} bytes).`);
  });

  $("#validate").addEventListener("click", async () => {
    const { errors } = checkLocally(textarea.value);
    showErrors(errors);
    if (errors.some((e) => e.path === "(top level)")) {
      setStatus(status, `${problems(errors.length)} found.`, "errors");
      return;
    }
    setStatus(status, "Checking with the server…");
    try {
      const ok = await api.validate(textarea.value);
      showErrors([]);
      setStatus(status, `Valid: ${ok.variables} variables, ${ok.objectives.length} objectives, population `
        + `${ok.population} × ${ok.generations} generations × ${ok.samples} samples. Nothing was created.`, "ok-msg");
    } catch (e) {
      showRefusal(status, e, "Not checked: ");
    }
  });

  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    const { errors } = checkLocally(textarea.value);
    if (errors.length && errors.some((e) => e.path === "(top level)")) {
      showErrors(errors);
      setStatus(status, "Not submitted: fix the JSON first.", "errors");
      return;
    }
    const button = $("#submit");
    button.disabled = true;
    setStatus(status, "Submitting…");
    try {
      const created = await api.submit(textarea.value);
      showErrors([]);
      status.replaceChildren(el("span", { class: "ok-msg" }, `Created study ${created.id} (${created.status}). `),
        el("a", { href: `/study.html?id=${created.id}` }, "Open it"));
      onCreated?.(created);
    } catch (e) {
      showRefusal(status, e, "Not submitted: ");
    } finally {
      button.disabled = false;
    }
  });
}
