// Setpoint and gain panel per loop: pending values against applied ones, explicit apply, presets, set i-terms.
import { api, guarded } from "./api.js";
import { on, state } from "./bus.js";
import { $, fmt, parseNum, toast } from "./format.js";

/** Per loop: the setpoint key of PUT /api/session/setpoints, the sample field it shows up in, units. */
const LOOPS = {
  roll: { setpoint: "roll_deg", sample: "roll_d_deg", unit: "deg" },
  pitch: { setpoint: "pitch_deg", sample: "pitch_d_deg", unit: "deg" },
  yaw: { setpoint: "yaw_deg", sample: "yaw_d_deg", unit: "deg" },
  speed: { setpoint: "u_mps", sample: "u_d_mps", unit: "m/s" },
  height: { setpoint: "height_m", sample: "height_d_m", unit: "m" },
  yaw_rate: { setpoint: "yaw_rate_dps", sample: "yaw_rate_d_dps", unit: "deg/s" },
};
const TERMS = ["P", "I", "D"];
const YAW_RATE_PATH = "setpoint.yaw_rate_dps";

/** The yaw rate the yaw-rate loop tracks, deg/s, or null while the yaw loop holds a heading (or the LLC is off). */
function activeYawRate() {
  const v = state.latest?.yaw_rate_d_dps;
  return Number.isFinite(v) ? v : null;
}

/** Flatten a nested gains document to {"height.P": 0.7, "filters.height_hz": 1, ...} (numbers only). */
export function flatten(doc, prefix = "", out = {}) {
  for (const [k, v] of Object.entries(doc ?? {})) {
    const path = prefix ? `${prefix}.${k}` : k;
    if (v && typeof v === "object" && !Array.isArray(v)) flatten(v, path, out);
    else if (typeof v === "number") out[path] = v;
  }
  return out;
}

/** Nest {"height.P": 0.5} back into {"height": {"P": 0.5}}. */
export function unflatten(flat) {
  const out = {};
  for (const [path, v] of Object.entries(flat)) {
    const keys = path.split(".");
    let node = out;
    keys.slice(0, -1).forEach((k) => { node = node[k] ??= {}; });
    node[keys[keys.length - 1]] = v;
  }
  return out;
}

function gainInput(path) {
  const input = document.createElement("input");
  input.type = "number";
  input.step = "any";
  input.dataset.path = path;
  input.className = "mutating";
  return input;
}

function cell(...children) {
  const td = document.createElement("td");
  td.append(...children);
  return td;
}

function appliedSpan(path) {
  const span = document.createElement("span");
  span.className = "applied";
  span.dataset.appliedFor = path;
  return span;
}

export class GainsPanel {
  constructor() {
    this.applied = {};      // flat path -> applied value (from GET /api/session/gains)
    this.inputs = new Map();
    this.built = false;
    $("btn-gains-apply").addEventListener("click", (e) => guarded(e.target, () => this.applyGains(), (err) => this.rejected(err)));
    $("btn-gains-revert").addEventListener("click", () => this.revert());
    $("btn-setpoints-apply").addEventListener("click", (e) => guarded(e.target, () => this.applySetpoints(), (err) => this.rejected(err)));
    $("btn-iterms").addEventListener("click", (e) => guarded(e.target, () => this.setIterms(), (err) => this.rejected(err)));
    $("btn-preset-load").addEventListener("click", (e) => guarded(e.target, () => this.loadPreset()));
    on("session", (s) => this.sessionChanged(s));
    setInterval(() => this.renderSetpoints(), 250);
  }

  /** A session started or another flight runs: show its applied gains, dropping the last one's pending edits. */
  sessionChanged(s) {
    const flight = s?.active ? s.flight_id : null;
    if (flight === this.flight) return;
    this.flight = flight;
    $("gains-status").textContent = "";
    if (flight !== null) this.refresh(true).then((ok) => { if (!ok && this.flight === flight) this.flight = undefined; });
  }

  /** GET the applied gains (GET /api/session/gains: {gains, units, max, presets}); pending edits are kept
   * unless `rebuild` builds the table afresh (a new session). Returns whether the gains were read. */
  async refresh(rebuild = false) {
    if (!state.session?.active) return false;
    let doc;
    try { doc = await api.gains(); } catch { return false; }
    this.document = doc;
    this.applied = flatten(doc.gains);
    if (!this.built || rebuild) this.build();
    this.showApplied();
    this.presets(doc);
    return true;
  }

  /** Show the applied values under each field, and in the fields that are not being edited. */
  showApplied() {
    for (const [path, input] of this.inputs) {
      const v = this.applied[path];
      const span = document.querySelector(`[data-applied-for="${CSS.escape(path)}"]`);
      if (span) span.textContent = `applied ${fmt(v, 4)}`;
      if (!input.classList.contains("pending")) input.value = v ?? "";
    }
  }

  presets(doc) {
    const names = Object.keys(doc.presets);
    const select = $("gain-preset");
    if (select.options.length === names.length) return;
    select.replaceChildren(...names.map((n) => new Option(n === "as_in_8" ? "as in [8] (Peddiraju)" : n === "retuned" ? "re-tuned (Table 3-1)" : n, n)));
  }

  /** Build the table once the first gains document tells which loops and settings exist. */
  build() {
    this.built = true;
    this.inputs = new Map();
    const tbody = document.querySelector("#gains-table tbody");
    tbody.replaceChildren();
    for (const [loop, info] of Object.entries(LOOPS)) {
      if (!(`${loop}.P` in this.applied)) continue;
      const tr = document.createElement("tr");
      tr.dataset.loop = loop;
      const name = document.createElement("td");
      name.className = "loop";
      name.textContent = loop.replace("_", " ");
      tr.append(name);
      const sp = gainInput(`setpoint.${info.setpoint}`);
      sp.classList.add("setpoint");
      sp.placeholder = info.unit;
      const spApplied = appliedSpan(`setpoint.${info.setpoint}`);
      tr.append(cell(sp, spApplied));
      TERMS.forEach((term, i) => {
        const path = `${loop}.${term}`;
        const input = gainInput(path);
        this.inputs.set(path, input);
        const unit = document.createElement("span");
        unit.className = "unit";
        unit.textContent = this.document.units?.[loop]?.[i] ?? "";
        tr.append(cell(input, unit, appliedSpan(path)));
      });
      const iterm = gainInput(`iterm.${loop}`);
      iterm.placeholder = "N";
      iterm.title = "integrator state to set, N per thruster (blank: leave)";
      const itermUnit = document.createElement("span");
      itermUnit.className = "unit";
      itermUnit.textContent = "N per thruster";
      tr.append(cell(iterm, itermUnit));
      tbody.append(tr);
    }
    const other = $("gains-other");
    other.replaceChildren();
    const loopPaths = new Set(this.inputs.keys());
    for (const path of Object.keys(this.applied)) {
      if (loopPaths.has(path)) continue;
      const label = document.createElement("label");
      label.textContent = `${path} `;
      const input = gainInput(path);
      this.inputs.set(path, input);
      label.append(input, appliedSpan(path));
      other.append(label);
    }
    for (const input of document.querySelectorAll("#tab-tune input[data-path]")) {
      input.addEventListener("input", () => this.markPending(input));
    }
    for (const el of document.querySelectorAll("#tab-tune .mutating")) el.disabled = !state.canWrite;
  }

  markPending(input) {
    input.classList.remove("rejected");
    input.parentElement.querySelector(".field-error")?.remove();
    const path = input.dataset.path;
    const v = parseNum(input.value);
    let pending;
    if (path === YAW_RATE_PATH) {   // shows the active rate; blank is the yaw loop (yaw hold)
      const rate = activeYawRate();
      pending = input.value.trim() === "" ? rate !== null : v !== null && v !== rate;
    } else {
      pending = path.startsWith("setpoint.") || path.startsWith("iterm.")
        ? v !== null : v !== null && v !== this.applied[path];
    }
    input.classList.toggle("pending", pending);
  }

  pendingGains() {
    const out = {};
    for (const [path, input] of this.inputs) if (input.classList.contains("pending")) out[path] = parseNum(input.value);
    return out;
  }

  async applyGains() {
    const pending = this.pendingGains();
    if (!Object.keys(pending).length) { toast("No pending gain changes"); return; }
    const res = await api.putGains(unflatten(pending));   // {gains}: the whole applied set
    this.applied = flatten(res.gains);
    for (const input of this.inputs.values()) input.classList.remove("pending");
    this.showApplied();
    $("gains-status").textContent = `applied ${Object.keys(pending).length} value(s) at ${new Date().toLocaleTimeString()}`;
    toast("Gains applied");
  }

  revert() {
    for (const [path, input] of this.inputs) { input.value = this.applied[path] ?? ""; this.markPending(input); }
    for (const input of document.querySelectorAll("#tab-tune input.setpoint, #tab-tune input[data-path^='iterm.']")) {
      input.value = ""; this.markPending(input);
    }
    this.showYawRate();
  }

  /** The yaw-rate field shows the rate being tracked (blank: yaw hold) unless it is being edited. */
  showYawRate(rate = activeYawRate()) {
    const input = document.querySelector(`#tab-tune input[data-path="${YAW_RATE_PATH}"]`);
    if (!input) return;
    input.classList.remove("pending");
    if (parseNum(input.value) !== rate) input.value = rate ?? "";
  }

  /** PUT the pending setpoints; a yaw setpoint, or a cleared yaw-rate field, returns to the yaw loop (yaw_rate_dps null). */
  async applySetpoints() {
    const body = {};
    for (const input of document.querySelectorAll("#tab-tune input.setpoint.pending")) {
      body[input.dataset.path.slice("setpoint.".length)] = parseNum(input.value);
    }
    if (!Object.keys(body).length) { toast("No pending setpoints"); return; }
    if ("yaw_deg" in body && !("yaw_rate_dps" in body)) body.yaw_rate_dps = null;
    await api.setSetpoints(body);
    for (const input of document.querySelectorAll("#tab-tune input.setpoint")) { input.value = ""; this.markPending(input); }
    this.showYawRate("yaw_rate_dps" in body ? body.yaw_rate_dps : activeYawRate());
    toast(body.yaw_rate_dps === null ? "Setpoints applied: yaw hold" : "Setpoints applied");
  }

  async setIterms() {
    const body = {};
    for (const input of document.querySelectorAll("#tab-tune input[data-path^='iterm.']")) {
      const v = parseNum(input.value);
      if (v !== null) body[input.dataset.path.slice("iterm.".length)] = v;
    }
    await api.setIterms(body);
    for (const input of document.querySelectorAll("#tab-tune input[data-path^='iterm.']")) { input.value = ""; this.markPending(input); }
    toast(Object.keys(body).length ? "i-terms set" : "i-terms reset");
  }

  async loadPreset() {
    const name = $("gain-preset").value;
    const flat = flatten(this.document.presets[name]);
    for (const [path, v] of Object.entries(flat)) {
      const input = this.inputs.get(path);
      if (input) { input.value = v; this.markPending(input); }
    }
    toast(`Preset ${name} loaded as pending values: review, then apply`);
  }

  /** Show a rejected value next to its field, with the server's reason. */
  rejected(err) {
    toast(`Rejected: ${err.message}`, true);
    $("gains-status").textContent = `rejected: ${err.message}`;
    for (const f of err.fields ?? []) {
      const input = [...document.querySelectorAll("#tab-tune input[data-path]")]
        .find((i) => f.path && (f.path.endsWith(i.dataset.path) || i.dataset.path.endsWith(f.path)
          || f.path.endsWith(i.dataset.path.replace(/^(setpoint|iterm)\./, ""))));
      if (!input) continue;
      input.classList.add("rejected");
      const msg = document.createElement("span");
      msg.className = "field-error";
      msg.textContent = f.msg;
      input.parentElement.querySelector(".field-error")?.remove();
      input.parentElement.append(msg);
    }
  }

  renderSetpoints() {
    const s = state.latest;
    const rate = activeYawRate();
    for (const [loop, info] of Object.entries(LOOPS)) {
      const span = document.querySelector(`[data-applied-for="setpoint.${info.setpoint}"]`);
      if (!span) continue;
      span.textContent = loop === "yaw" && rate !== null ? "now: yaw-rate loop"
        : loop === "yaw_rate" && rate === null && Number.isFinite(s?.yaw_d_deg) ? "now: yaw hold (blank)"
          : `now ${fmt(s?.[info.sample], 2)} ${info.unit}`;
    }
    const input = document.querySelector(`#tab-tune input[data-path="${YAW_RATE_PATH}"]`);
    if (input && !input.classList.contains("pending")) this.showYawRate(rate);
  }
}
