// The submit form: load a shipped example or a file, edit its main settings in a few
// fields or in the JSON, check it, submit it, and show the server's 422 errors against
// their field paths.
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

// The study fields above the editor: name, search, population, generations, samples and
// seed. They edit the JSON (a change rewrites the whole text as JSON.stringify(doc, null, 2))
// and follow it (an edit of the text, a loaded example or file). While the text is no JSON
// object they are off and the text stays as typed.
const NUMBER_FIELDS = [  // the bounds are solver/study.py's (StudySpec)
  { id: "f-population", section: "algorithm", key: "population", label: "Population", fallback: 100 },
  { id: "f-generations", section: "algorithm", key: "generations", label: "Generations", fallback: 10 },
  { id: "f-samples", section: "uncertainty", key: "samples", label: "Samples", fallback: 20 },
  { id: "f-seed", section: "algorithm", key: "seed", label: "Seed", fallback: 1 },
];
// the inner generations and the pre-screening factor a switch to either search starts with
// (docs/study-file.md, "algorithm"; docs/benchmarks.md, "Front quality")
const SEARCH_DEFAULTS = { surrogate_generations: 40, prescreen: 20 };
const PLAIN = ["nsga2", "nsga3", "agemoea", "smsemoa"];

const isObject = (v) => v !== null && typeof v === "object" && !Array.isArray(v);
const count = (n) => Number(n).toLocaleString("en-GB");

function parseObject(text) {
  try {
    const doc = JSON.parse(text);
    return isObject(doc) ? { doc } : { problem: "The JSON is not an object: the fields are off until it is one." };
  } catch (e) {
    return { problem: text.trim()
      ? "The JSON does not parse (Validate names where): the fields are off until it does; the text is kept as typed."
      : "Load an example, upload a file or paste a study: these fields then edit its JSON." };
  }
}

// The search a document's "algorithm" names: a <select> value, "" when no option fits.
// NSGA-II with surrogate_generations left out is the default search, the surrogate one;
// plain NSGA-II says surrogate_generations 0 (docs/study-file.md, "The search").
function searchOf(alg) {
  const name = alg.name ?? "nsga2";
  const inner = alg.surrogate_generations ?? null;
  const factor = alg.prescreen ?? 1;
  if (name === "nsga2" && !(factor > 1) && (inner === null || inner > 0)) return "surrogates";
  if (name === "nsga2" && factor > 1 && !inner) return "prescreen";
  if (!inner && !(factor > 1) && PLAIN.includes(name)) return name;
  return "";
}

function initStudyFields(textarea) {
  const fieldset = $("#study-fields");
  const note = $("#study-fields-note");
  const nameInput = $("#f-name");
  const search = $("#f-search");
  const remembered = { ...SEARCH_DEFAULTS };  // the last count the JSON gave, for a switch back

  function setSearchLabels() {
    search.querySelector('option[value="surrogates"]').textContent =
      `NSGA-II with quadratic surrogates (${remembered.surrogate_generations} inner generations)`;
    search.querySelector('option[value="prescreen"]').textContent =
      `NSGA-II with ${remembered.prescreen}-fold k-NN pre-screening`;
  }

  // What the inputs hold that the JSON cannot take (or takes but will refuse).
  function inputProblems() {
    const out = [];
    for (const f of NUMBER_FIELDS) {
      const input = $(`#${f.id}`);
      if (input.disabled) continue;
      const range = `a whole number from ${count(input.min)} to ${count(input.max)}`;
      if (input.value === "" || !Number.isFinite(input.valueAsNumber)) {
        if (input.dataset.edited) out.push(`${f.label}: enter ${range} (the JSON keeps its value)`);
      } else if (!input.validity.valid) {
        out.push(`${f.label}: must be ${range}; Validate and Submit will refuse ${input.value}`);
      }
      input.setAttribute("aria-invalid", input.validity.valid && !(input.dataset.edited && input.value === "") ? "false" : "true");
    }
    return out;
  }

  // The form from the text; ``keep`` is the input being typed in, which keeps what it shows.
  function sync(keep = null) {
    const { doc, problem } = parseObject(textarea.value);
    fieldset.disabled = !doc;
    if (!doc) {
      note.textContent = problem;
      return;
    }
    const notes = [];
    if (keep !== nameInput) nameInput.value = typeof doc.name === "string" ? doc.name : "";
    if (doc.name !== undefined && typeof doc.name !== "string") notes.push("name in the JSON is not a string");
    for (const f of NUMBER_FIELDS) {
      const input = $(`#${f.id}`);
      const section = doc[f.section];
      input.disabled = section !== undefined && !isObject(section);
      if (input.disabled) {
        notes.push(`${f.section} in the JSON is not an object: edit it there`);
        if (keep !== input) input.value = "";
        continue;
      }
      const value = section?.[f.key];
      input.placeholder = `${f.fallback} (default)`;
      if (keep !== input) {
        input.value = typeof value === "number" && Number.isFinite(value) ? String(value) : "";
        delete input.dataset.edited;
      }
      if (value !== undefined && !(typeof value === "number" && Number.isFinite(value))) {
        notes.push(`${f.section}.${f.key} in the JSON is not a number`);
      }
    }
    const alg = doc.algorithm;
    search.disabled = alg !== undefined && !isObject(alg);
    if (!search.disabled) {
      const a = alg || {};
      if (a.surrogate_generations > 0) remembered.surrogate_generations = a.surrogate_generations;
      if (a.prescreen > 1) remembered.prescreen = a.prescreen;
      setSearchLabels();
      if (keep !== search) search.value = searchOf(a);
      if (!search.value) notes.push("the JSON's algorithm is none of the searches listed: edit it there");
    }
    note.textContent = [...new Set([...notes, ...inputProblems()])].join("; ");
  }

  // One input changed: into the document, and the document back into the text.
  function write(input) {
    const { doc } = parseObject(textarea.value);
    if (!doc) return sync();
    if (input === nameInput) {
      doc.name = nameInput.value;
    } else if (input === search) {
      if (!search.value) return sync(search);
      const alg = isObject(doc.algorithm) ? doc.algorithm : (doc.algorithm = {});
      alg.name = search.value === "surrogates" || search.value === "prescreen" ? "nsga2" : search.value;
      delete alg.surrogate_generations;
      delete alg.prescreen;
      if (search.value !== "surrogates") {
        delete alg.surrogate_population;
        delete alg.surrogate_ridge;
      }
      if (search.value === "surrogates") alg.surrogate_generations = remembered.surrogate_generations;
      if (search.value === "nsga2") alg.surrogate_generations = 0;  // left out, it means the default
      if (search.value === "prescreen") alg.prescreen = remembered.prescreen;
    } else {
      const f = NUMBER_FIELDS.find((x) => x.id === input.id);
      input.dataset.edited = "1";
      if (input.value !== "" && Number.isFinite(input.valueAsNumber)) {
        const section = isObject(doc[f.section]) ? doc[f.section] : (doc[f.section] = {});
        section[f.key] = input.valueAsNumber;
      } else {
        return sync(input);  // nothing a JSON number could hold: the text is left alone
      }
    }
    const top = textarea.scrollTop;
    textarea.value = JSON.stringify(doc, null, 2);
    textarea.scrollTop = top;
    sync(input);
  }

  fieldset.addEventListener("input", (ev) => {
    if (ev.target.matches("input, select")) write(ev.target);
  });
  // Enter in a field is no submission: only the Submit button creates a study
  fieldset.addEventListener("keydown", (ev) => {
    if (ev.key === "Enter" && ev.target.matches("input")) ev.preventDefault();
  });
  textarea.addEventListener("input", () => sync());
  sync();
  return () => sync();
}

export function initSubmitForm({ onCreated }) {
  const form = $("#submit-form");
  const textarea = $("#study-json");
  const status = $("#form-status");
  const syncFields = initStudyFields(textarea);
  loadExamples();
  const gapRun = new URLSearchParams(window.location.search).get("gap");
  if (gapRun) loadFromGapRun(gapRun, textarea, status).then(syncFields);

  $("#load-example").addEventListener("click", async () => {
    const file = $("#example").value;
    if (!file) return;
    try {
      const doc = await api.example(file);
      textarea.value = JSON.stringify(doc, null, 2);
      syncFields();
      showErrors([]);
      setStatus(status, `Loaded ${file}. Edit it (e.g. a smaller population) and submit.`);
    } catch (e) {
      setStatus(status, `Could not load ${file}: ${e.message}`, "errors");
    }
  });

  $("#upload").addEventListener("change", async (ev) => {
    const file = ev.target.files?.[0];
    if (!file) return;
    textarea.value = await file.text();
    syncFields();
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
