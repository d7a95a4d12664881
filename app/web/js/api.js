// HTTP access to the mountopt API: JSON in, JSON out, errors as ApiError with field paths.

export class ApiError extends Error {
  constructor(status, body, message) {
    const items = ApiError.items(body);
    super(message || (items.length ? items.map(ApiError.text).join("; ") : `HTTP ${status}`));
    this.status = status; // 0: no answer at all (network down, request aborted)
    this.body = body;
    this.items = items;
  }

  // 422 bodies are {detail: [{path, msg}], errors: [...]}; 404/409 are {detail: "text"}.
  static items(body) {
    if (!body) return [];
    if (Array.isArray(body.detail)) return body.detail.map((d) => ({ path: d.path ?? "(top level)", msg: d.msg ?? String(d) }));
    if (typeof body.detail === "string") return [{ path: "(top level)", msg: body.detail }];
    return [];
  }

  // One item as a sentence: "(top level)" is the API's name for the whole document, not
  // something to show a reader.
  static text(item) {
    return item.path === "(top level)" ? item.msg : `${item.path}: ${item.msg}`;
  }

  // Worth asking again later: no answer, or the server (or a proxy in front) failed.
  get transient() {
    return this.status === 0 || this.status >= 500;
  }
}

async function request(method, url, body) {
  const init = { method, headers: { accept: "application/json" } };
  if (body !== undefined) {
    init.headers["content-type"] = "application/json";
    init.body = typeof body === "string" ? body : JSON.stringify(body);
  }
  let response, text;
  try {
    response = await fetch(url, init);
    text = await response.text();
  } catch (e) {
    throw new ApiError(0, null, `could not reach the server (${e.message})`);
  }
  let data = null;
  if (text) {
    try {
      data = JSON.parse(text);
    } catch {
      // not the API's answer (a proxy's error page, a crash): say so, not the raw HTML
      throw new ApiError(response.status, null, response.ok ? "the server's answer is not JSON"
        : `could not reach the server (HTTP ${response.status})`);
    }
  }
  if (!response.ok) throw new ApiError(response.status, data);
  return data;
}

// The viewer's binary form of the stored generations (app/api/routes/viewer.py): float64 columns.
async function population(id) {
  const response = await fetch(`/viewer/studies/${id}/population`);
  if (!response.ok) throw new ApiError(response.status, null);
  const layout = Object.fromEntries((response.headers.get("x-mountopt-layout") || "").split(";")
    .filter(Boolean).map((kv) => { const [k, v] = kv.split("="); return [k, Number(v)]; }));
  return { layout, buffer: await response.arrayBuffer() };
}

export const getJSON = (url) => request("GET", url);
export const postJSON = (url, body) => request("POST", url, body);
export const deleteJSON = (url) => request("DELETE", url);

export const api = {
  studies: (limit = 100) => getJSON(`/api/studies?limit=${limit}`),
  study: (id) => getJSON(`/api/studies/${id}`),
  spec: (id) => getJSON(`/api/studies/${id}/spec`),
  pareto: (id) => getJSON(`/api/studies/${id}/pareto`),
  population,
  generations: (id) => getJSON(`/api/studies/${id}/generations`),
  generation: (id, index) => getJSON(`/api/studies/${id}/generations?offset=${index}&limit=1`),
  design: (id, k) => getJSON(`/api/studies/${id}/designs/${k}`),
  populationDesign: (id, g, i) => getJSON(`/api/studies/${id}/generations/${g}/designs/${i}`),
  examples: () => getJSON("/api/examples"),
  example: (file) => getJSON(`/api/examples/${encodeURIComponent(file)}`),
  gapSystem: (id) => getJSON(`/api/gap/${encodeURIComponent(id)}/system.json`),
  submit: (text) => postJSON("/api/studies", text),
  validate: (text) => postJSON("/api/studies/validate", text),
  cancel: (id) => postJSON(`/api/studies/${id}/cancel`),
  deleteStudy: (id) => deleteJSON(`/api/studies/${id}`),
  csvUrl: (id) => `/api/studies/${id}/export.csv`,
};
