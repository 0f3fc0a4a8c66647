// The Flights page's Calibrate panel: fit model parameters to the selected stored flight's log
// (POST /api/flights/{id}/calibrate, a job polled for its progress), show the fitted values with their
// intervals and verdicts and the before/after plots, save the result as a named preset; and the
// session form's preset list (GET /api/presets: built-in and saved).
import { api, guarded } from "./api.js";
import { on, state } from "./bus.js";
import { $, parseNum, toast } from "./format.js";

/** The parameters offered as checkboxes (mk2-parameters.md keys; others can be typed). */
export const COMMON_KEYS = ["C_d", "C_A0", "k_omega", "m11", "m22", "m33", "r_cg.z", "J.xx", "J.yy", "J.zz", "tau_thrust"];
const DEFAULT_KEYS = ["C_d"];
const POLL_MS = 300;
const NAME_RE = /^[A-Za-z0-9_-]{1,64}$/;

/** A number for the table: 4 significant digits, an en dash when blank. */
function num(value) {
  if (value === null || value === undefined || !Number.isFinite(Number(value))) return "\u2013";
  const text = Number(value).toPrecision(4);   // trailing zeros of the fraction dropped: 0.6700 -> 0.67, 1000 stays
  return text.includes(".") ? text.replace(/(\.\d*?)0+(?=e|$)/, "$1").replace(/\.(?=e|$)/, "") : text;
}

function cell(tag, text, cls) {
  const el = document.createElement(tag);
  el.textContent = text ?? "";
  if (cls) el.className = cls;
  return el;
}

/** Fill the session form's preset select (#sim-preset) with every preset the server has, keeping the choice. */
export async function refreshPresetList() {
  const doc = await api.presets();
  const select = $("sim-preset");
  const chosen = select.value;
  const names = doc.presets.map((p) => p.name);
  select.replaceChildren(...doc.presets.map((p) => {
    const option = new Option(p.builtin ? p.name : `${p.name} (saved)`, p.name);
    if (!p.builtin) option.title = p.note ?? `saved: ${Object.keys(p.params).join(", ")} on ${p.base}`;
    return option;
  }));
  if (chosen && !names.includes(chosen)) select.append(new Option(chosen, chosen));   // a running session's
  select.value = chosen || "mk2";
  return doc.presets;
}

/** A 95 % interval [lo, hi] (an unbounded end is null). */
function intervalText(interval) {
  if (!Array.isArray(interval) || interval.length !== 2) return "\u2013";
  const end = (v, inf) => (v === null || v === undefined ? inf : num(v));
  return `${end(interval[0], "\u2212\u221e")} \u2026 ${end(interval[1], "\u221e")}`;
}

export class CalibratePanel {
  constructor() {
    this.flightId = null;
    this.job = null;        // the job being shown: its id
    this.result = null;     // the finished job's status
    this.pollTimer = 0;
    this.renderKeys();
    $("btn-calibrate").addEventListener("click", (e) => guarded(e.target, () => this.run()));
    $("btn-calib-save").addEventListener("click", (e) => guarded(e.target, () => this.save()));
    for (const id of ["calib-from", "calib-to", "calib-extra"]) $(id).addEventListener("input", () => this.updateReason());
    $("calib-keys").addEventListener("change", () => this.updateReason());
    $("calib-name").addEventListener("input", () => this.updateSaveReason());
    on("access", () => { this.updateReason(); this.updateSaveReason(); });   // the token's verdict re-enables .mutating
    guarded(null, () => refreshPresetList());
    this.updateReason();
    this.updateSaveReason();
  }

  renderKeys() {
    $("calib-keys").replaceChildren(...COMMON_KEYS.map((key) => {
      const label = document.createElement("label");
      const box = document.createElement("input");
      box.type = "checkbox";
      box.value = key;
      box.checked = DEFAULT_KEYS.includes(key);
      label.append(box, ` ${key}`);
      return label;
    }));
  }

  /** A stored flight was opened on the page: calibrate that one (a finished result of another is cleared). */
  select(flight) {
    this.flightId = flight.id;
    this.flightStatus = flight.status;
    if (this.result && this.result.flight_id !== flight.id && !this.running()) this.clearResult();
    this.updateReason();
  }

  running() {
    return this.job !== null && this.result === null;
  }

  /** The keys to fit: the ticked ones and the typed ones (comma-separated), each once. */
  keys() {
    const ticked = [...document.querySelectorAll("#calib-keys input:checked")].map((b) => b.value);
    const typed = $("calib-extra").value.split(",").map((s) => s.trim()).filter(Boolean);
    return [...new Set([...ticked, ...typed])];
  }

  reason() {
    const from = parseNum($("calib-from").value), to = parseNum($("calib-to").value);
    if (this.flightId === null) return "choose a flight";
    if (this.flightStatus === "active") return "the flight is still flying: stop the session first";
    if (!this.keys().length) return "choose at least one parameter";
    if (from !== null && to !== null && from >= to) return "the time window is empty: from must be before to";
    if (this.running()) return "running\u2026";
    return "";
  }

  updateReason() {
    const reason = this.reason();
    $("btn-calibrate").disabled = Boolean(reason) || !state.canWrite;
    if (!this.running()) $("calib-status").textContent = reason || (this.result ? this.summary() : "");
  }

  clearResult() {
    this.result = null;
    this.job = null;
    $("calib-table").hidden = true;
    $("calib-table").querySelector("tbody").replaceChildren();
    $("calib-rms").replaceChildren();
    $("calib-plots").replaceChildren();
    $("calib-save-row").hidden = true;
    $("calib-progress").hidden = true;
  }

  async run() {
    const body = { fit: this.keys() };
    const from = parseNum($("calib-from").value), to = parseNum($("calib-to").value);
    if (from !== null) body.from_s = from;
    if (to !== null) body.to_s = to;
    const flightId = this.flightId;
    this.clearResult();
    $("calib-status").textContent = "loading the log\u2026";
    let started;
    try {
      started = await api.calibrate(flightId, body);
    } catch (err) {
      $("calib-status").textContent = err.message;
      throw err;
    }
    this.job = started.job;
    this.showProgress(started);
    await this.poll();
  }

  showProgress(status) {
    const bar = $("calib-progress");
    bar.hidden = false;
    bar.value = status.progress ?? 0;
    $("calib-status").textContent = `flight ${status.flight_id}: fitting ${status.fit.join(", ")}\u2026 ${Math.round(100 * (status.progress ?? 0))} %`;
  }

  /** Poll the job until it is done or failed; then show its result or its error. */
  async poll() {
    const job = this.job;
    for (;;) {
      let status;
      try {
        status = await api.calibration(job);
      } catch (err) {   // the server restarted (the job is gone) or cannot be reached: stop following it
        if (this.job === job) this.job = null;
        $("calib-progress").hidden = true;
        $("calib-status").textContent = `lost the calibration: ${err.message}`;
        this.updateReason();
        throw err;
      }
      if (this.job !== job) return;   // another run replaced it
      if (status.state === "running") {
        this.showProgress(status);
        await new Promise((resolve) => { this.pollTimer = setTimeout(resolve, POLL_MS); });
        continue;
      }
      $("calib-progress").hidden = true;
      if (status.state === "failed") {
        this.job = null;
        $("calib-status").textContent = `calibration failed: ${status.error}`;
        toast(`calibration failed: ${status.error}`, true);
        this.updateReason();
        return;
      }
      this.result = status;
      this.renderResult(status);
      this.updateReason();
      return;
    }
  }

  summary() {
    const s = this.result, r = s.result ?? {};
    const window = r.window_s ? ` over ${num(r.window_s[0])}\u2013${num(r.window_s[1])} s (${r.segments} segments of ${num(r.segment_s)} s)` : "";
    return `flight ${s.flight_id}: ${s.fit.join(", ")} from preset ${s.preset}${window}, done in ${num(s.elapsed_s)} s`;
  }

  renderResult(status) {
    const result = status.result ?? {};   // Identification.to_dict()
    $("calib-table").querySelector("tbody").replaceChildren(...(result.parameters ?? []).map((r) => {
      const tr = document.createElement("tr");
      tr.dataset.key = r.key;
      tr.append(cell("td", r.key), cell("td", num(r.preset)), cell("td", num(r.fitted)),
        cell("td", intervalText(r.interval)), cell("td", r.verdict, r.identified ? "verdict ok" : "verdict poor"));
      return tr;
    }));
    $("calib-table").hidden = false;
    const rms = Object.entries(result.rms ?? {});
    $("calib-rms").replaceChildren(...(rms.length ? [cell("span", "residual RMS, before \u2192 after:")] : []),
      ...rms.map(([ch, v]) => cell("span", `${ch} ${num(v.before)} \u2192 ${num(v.after)}`)),
      ...(result.notes ?? []).map((n) => cell("span", n, "muted")));
    $("calib-plots").replaceChildren(...status.plots.map((name) => {
      const figure = document.createElement("figure");
      const img = document.createElement("img");
      img.src = api.calibrationPlotUrl(status.job, name);
      img.alt = `${name}: logged against simulated channels`;
      img.dataset.plot = name;
      figure.append(img, cell("figcaption", name.replace(/[_-]/g, " ")));
      return figure;
    }));
    $("calib-name").value ||= `flight-${status.flight_id}-fit`;
    $("calib-save-row").hidden = false;
    this.updateSaveReason();
  }

  updateSaveReason() {
    const name = $("calib-name").value.trim();
    const identified = (this.result?.result?.parameters ?? []).some((p) => p.identified);
    const reason = !this.result ? "run a calibration first"
      : !identified ? "no parameter was identified: the preset would hold the base's values only"
        : !NAME_RE.test(name) ? "name: 1 to 64 letters, digits, _ or -" : "";
    $("calib-saved").textContent = reason;
    $("btn-calib-save").disabled = Boolean(reason) || !state.canWrite;
  }

  /** Save the fitted parameters as a preset on the base the calibration started from; list it in the session form. */
  async save() {
    const s = this.result;
    const name = $("calib-name").value.trim();
    const params = s.result?.params ?? {};
    const note = `calibrated from flight ${s.flight_id} (${s.fit.join(", ")}` +
      `${s.from_s !== null || s.to_s !== null ? `, ${s.from_s ?? 0} to ${s.to_s ?? "end"} s` : ""})`;
    let saved;
    try {
      saved = await api.savePreset({ name, params, base: s.preset, note });
    } catch (err) {
      $("calib-saved").textContent = err.message;
      throw err;
    }
    await refreshPresetList();
    $("calib-saved").textContent = `saved as preset ${saved.name}: choose it in the session form to fly it`;
    toast(`preset ${saved.name} saved`);
  }
}
