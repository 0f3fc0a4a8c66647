// REST client for the server's API (issue 4 sec 4): every path the GUI uses is here.
import { state } from "./bus.js";
import { getToken, tokenAccepted, tokenRejected } from "./auth.js";
import { toast } from "./format.js";

/** An HTTP error with a one-line message naming the field the server rejected. */
export class ApiError extends Error {
  constructor(status, message, fields = []) {
    super(message);
    this.status = status;
    this.fields = fields;   // [{path: "height.P", msg: "..."}]
  }
}

/** Turn a FastAPI-style error body into {message, fields}. */
export function describeError(status, body) {
  const detail = body && typeof body === "object" ? body.detail : body;
  if (Array.isArray(detail)) {
    const fields = detail.map((d) => ({
      path: (d.loc ?? []).filter((p) => p !== "body" && p !== "query").join("."),
      msg: d.msg ?? String(d),
    }));
    return { message: fields.map((f) => (f.path ? `${f.path}: ${f.msg}` : f.msg)).join("; "), fields };
  }
  const text = detail ? String(detail) : `HTTP ${status}`;
  const named = /^([\w.[\]]+): (.*)$/.exec(text);   // "height.P: 99 is out of range ..."
  return { message: text, fields: named ? [{ path: named[1], msg: named[2] }] : [] };
}

async function request(method, path, { json, form, raw = false } = {}) {
  const headers = {};
  const token = getToken();
  if (token) headers.Authorization = `Bearer ${token}`;
  let body;
  if (json !== undefined) { headers["Content-Type"] = "application/json"; body = JSON.stringify(json); }
  if (form !== undefined) body = form;
  const res = await fetch(path, { method, headers, body });
  if (!res.ok) {
    const text = await res.text();
    let parsed = text;
    try { parsed = JSON.parse(text); } catch { /* plain text body */ }
    const { message, fields } = describeError(res.status, parsed);
    if (res.status === 401 && method !== "GET") tokenRejected(message);   // a 403 is the role's: the token stays
    throw new ApiError(res.status, message, fields);
  }
  if (method !== "GET" && token) tokenAccepted();
  if (raw) return res;
  if (res.status === 204) return null;
  const type = res.headers.get("content-type") ?? "";
  return type.includes("json") ? res.json() : res.text();
}

/** Query parameters naming the geodetic origin of the local NED frame (the GPS base antenna), if given. */
function originQuery(origin, sep) {
  if (!origin) return "";
  return `${sep}origin_lat_deg=${origin.lat_deg}&origin_lon_deg=${origin.lon_deg}`;
}

export const api = {
  health: () => request("GET", "/api/health"),
  // session and vehicle
  session: () => request("GET", "/api/session"),
  startSession: (body) => request("POST", "/api/session", { json: body }),
  stopSession: () => request("DELETE", "/api/session"),
  setMode: (body) => request("PUT", "/api/session/mode", { json: body }),
  setSetpoints: (body) => request("PUT", "/api/session/setpoints", { json: body }),
  gains: () => request("GET", "/api/session/gains"),
  putGains: (body) => request("PUT", "/api/session/gains", { json: body }),
  setIterms: (body) => request("POST", "/api/session/iterms", { json: body }),
  flyMission: (id) => request("POST", "/api/session/mission", { json: { mission_id: id } }),
  setSim: (body) => request("PUT", "/api/session/sim", { json: body }),
  // missions
  missions: () => request("GET", "/api/missions"),
  mission: (id) => request("GET", `/api/missions/${id}?format=json`),
  createMission: (body) => request("POST", "/api/missions", { json: body }),
  importMission: (file, origin) => {
    const form = new FormData();
    form.append("file", file, file.name);
    return request("POST", `/api/missions${originQuery(origin, "?")}`, { form });
  },
  updateMission: (id, body) => request("PUT", `/api/missions/${id}`, { json: body }),
  deleteMission: (id) => request("DELETE", `/api/missions/${id}`),
  exportMission: (id, format, origin) => request("GET", `/api/missions/${id}?format=${format}${originQuery(origin, "&")}`, { raw: true }),
  // flights
  flights: (status) => request("GET", `/api/flights${status ? `?status=${encodeURIComponent(status)}` : ""}`),
  flight: (id) => request("GET", `/api/flights/${id}`),
  flightCsvUrl: (id, params = {}) => {
    const q = new URLSearchParams(Object.entries(params).filter(([, v]) => v !== null && v !== undefined && v !== ""));
    return `/api/flights/${id}/log.csv${q.size ? `?${q}` : ""}`;
  },
  /** A window of stored samples as columns: {columns, count, decimated, bucket_s, t_min, t_max, data: {column: []}}. */
  flightSamples: (id, params = {}) => {
    const q = new URLSearchParams(Object.entries(params).filter(([, v]) => v !== null && v !== undefined && v !== ""));
    return request("GET", `/api/flights/${id}/samples${q.size ? `?${q}` : ""}`);
  },
  flightMetrics: (id) => request("GET", `/api/flights/${id}/metrics`),
  // calibration of the model from a stored flight, and the parameter presets
  calibrate: (id, body) => request("POST", `/api/flights/${id}/calibrate`, { json: body }),
  calibration: (job) => request("GET", `/api/calibrations/${encodeURIComponent(job)}`),
  calibrationPlotUrl: (job, name) => `/api/calibrations/${encodeURIComponent(job)}/plots/${encodeURIComponent(name)}.png`,
  presets: () => request("GET", "/api/presets"),
  savePreset: (body) => request("POST", "/api/presets", { json: body }),
};

/** Run `fn` for a button: disables it meanwhile and reports failure in the toast; returns the result or null. */
export async function guarded(button, fn, onError) {
  if (button) button.disabled = true;
  try {
    return await fn();
  } catch (err) {
    if (onError) onError(err);
    else toast(err.message, true);
    return null;
  } finally {
    if (button) button.disabled = !state.canWrite && button.classList.contains("mutating");
  }
}
