// HTTP access to the mountopt API: JSON in, JSON out, errors as ApiError with field paths.

export class ApiError extends Error {
  constructor(status, body) {
    const items = ApiError.items(body);
    super(items.length ? items.map((i) => `${i.path}: ${i.msg}`).join("; ") : `HTTP ${status}`);
    this.status = status;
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
}

async function request(method, url, body) {
  const init = { method, headers: { accept: "application/json" } };
  if (body !== undefined) {
    init.headers["content-type"] = "application/json";
    init.body = typeof body === "string" ? body : JSON.stringify(body);
  }
  const response = await fetch(url, init);
  const text = await response.text();
  let data = null;
  if (text) {
    try { data = JSON.parse(text); } catch { data = { detail: text }; }
  }
  if (!response.ok) throw new ApiError(response.status, data);
  return data;
}

// The viewer's binary form of the stored generations (app/web_routes.py): float64 columns.
async function population(id) {
  const response = await fetch(`/viewer/studies/${id}/population`);
  if (!response.ok) throw new ApiError(response.status, null);
  const layout = Object.fromEntries((response.headers.get("x-mountopt-layout") || "").split(";")
    .filter(Boolean).map((kv) => { const [k, v] = kv.split("="); return [k, Number(v)]; }));
  return { layout, buffer: await response.arrayBuffer() };
}

export const getJSON = (url) => request("GET", url);
export const postJSON = (url, body) => request("POST", url, body);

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
  csvUrl: (id) => `/api/studies/${id}/export.csv`,
};
