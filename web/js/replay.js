// Replay of a stored flight in the Fly view: the readouts, thrusters, plots and plan view are fed from windows
// of the flight's stored samples (GET /api/flights/{id}/samples) as live telemetry feeds them, on a clock that
// plays, pauses, scrubs and runs at 0.25x to 20x. Nothing in replay commands: the command controls are
// disabled, with the reason, while the live session keeps running (and storing) underneath.
import { api } from "./api.js";
import { applyAccess } from "./auth.js";
import { on, state } from "./bus.js";
import { $, toast } from "./format.js";
import { fromServer } from "./mission.js";
import { SampleWindow } from "./samples.js";
import { maskYawSetpoint } from "./telemetry.js";

export const SPEEDS = [0.25, 0.5, 1, 2, 5, 10, 20];
const BACK_S = 125;          // history held behind the replay time: the longest plot window, and some
const AHEAD_S = 30;          // read ahead of it, at 1x; more at higher speeds, up to MAX_AHEAD_S
const MAX_AHEAD_S = 90;      // at 20x: 4.5 s of wall time, read in small steps as it plays
const FETCH_POINTS = 40000;  // a window of samples is read as stored (50 Hz: 155 s is 7,750 rows)
const COMMAND_CONTROLS = ".mutating, #joy-enable";   // every control that sends a command, and the joystick
const REBUILD_JUMP_S = 5;    // a step larger than this (a scrub) rebuilds the plot window instead of appending

/** The index of the first row whose t_s is > t (rows sorted by t_s). */
function upperBound(rows, t) {
  let lo = 0, hi = rows.length;
  while (lo < hi) {
    const mid = (lo + hi) >> 1;
    if (rows[mid].t_s <= t) lo = mid + 1; else hi = mid;
  }
  return lo;
}

/** Columnar {data: {column: [..]}} to row objects, with the yaw setpoint masked as live samples are. */
function toRows(doc) {
  const t = doc.data.t_s;
  return t.map((_, i) => maskYawSetpoint(Object.fromEntries(doc.columns.map((c) => [c, doc.data[c][i]]))));
}

export class Replay {
  /**
   * @param columns   the columns the views read (the plot window's and the readouts')
   * @param capacity  the plot window's capacity, samples
   * @param fetched   more columns the current sample needs (readouts, thrusters)
   * @param onChange  called when replay starts or ends (the views switch what they read)
   */
  constructor(columns, capacity, { fetched = [], onChange = () => {} } = {}) {
    this.columns = [...new Set(["t_s", "mode", ...columns, ...fetched])];
    this.window = new SampleWindow(columns, capacity);
    this.onChange = onChange;
    this.active = false;
    this.flight = null;
    this.mission = null;
    this.rows = [];
    this.bufFrom = Infinity;
    this.bufTo = -Infinity;
    this.loading = null;
    this.generation = 0;
    this.t = 0;
    this.fedTo = null;
    this.current = null;
    this.playing = false;
    this.speed = 1;
    this.lastNow = null;
    this.dragging = false;
    this.wire();
    on("access", () => { if (this.active) this.lockCommands(); });   // a token change re-enables them
  }

  wire() {
    const range = $("replay-time");
    $("btn-replay-play").addEventListener("click", () => this.setPlaying(!this.playing));
    $("btn-replay-exit").addEventListener("click", () => this.stop());
    $("replay-speed").replaceChildren(...SPEEDS.map((s) => {
      const o = document.createElement("option");
      o.value = String(s);
      o.textContent = `${s}x`;
      o.selected = s === 1;
      return o;
    }));
    $("replay-speed").addEventListener("change", () => { this.speed = Number($("replay-speed").value); });
    range.addEventListener("pointerdown", () => { this.dragging = true; });
    range.addEventListener("pointerup", () => { this.dragging = false; });
    range.addEventListener("input", () => this.seek(Number(range.value)));
    range.addEventListener("mousemove", (e) => {
      const box = range.getBoundingClientRect();
      const frac = Math.min(1, Math.max(0, (e.clientX - box.left) / box.width));
      $("replay-hover").textContent = `cursor: t ${(this.tMin + frac * (this.tMax - this.tMin)).toFixed(2)} s`;
    });
    range.addEventListener("mouseleave", () => { $("replay-hover").textContent = ""; });
  }

  /** Replay stored flight `id` from its start, paused. */
  async start(id) {
    const flight = await api.flight(id);
    const overview = await api.flightSamples(id, { columns: "t_s", max_points: 4 });
    if (!overview.count) throw new Error(`flight ${id} has no stored samples to replay`);
    this.generation++;
    this.flight = flight;
    this.events = (flight.events ?? []).filter((ev) => Number.isFinite(ev.t_s));
    this.tMin = overview.t_min;
    this.tMax = overview.t_max;
    this.rows = [];
    this.bufFrom = Infinity;
    this.bufTo = -Infinity;
    this.loading = null;
    this.mission = null;
    this.t = this.tMin;
    this.fedTo = null;
    this.current = null;
    this.window.clear();
    this.setPlaying(false);
    const range = $("replay-time");
    range.min = String(this.tMin);
    range.max = String(this.tMax);
    range.step = "0.02";
    range.value = String(this.tMin);
    this.active = true;
    document.body.classList.add("replaying");
    $("replay-bar").hidden = false;
    this.showTitle();
    this.lockCommands();
    this.onChange(true);
    if (flight.mission_id) {
      api.mission(flight.mission_id).then((m) => { if (this.flight === flight) { this.mission = fromServer(m); this.onChange(true); } })
        .catch(() => {});
    }
    await this.load(this.t);
  }

  /** Back to live: the views read the live session again, and the commands are as the token allows. */
  stop() {
    if (!this.active) return;
    this.generation++;
    this.active = false;
    this.playing = false;
    this.flight = null;
    this.current = null;
    document.body.classList.remove("replaying");
    $("replay-bar").hidden = true;
    for (const el of document.querySelectorAll("[data-replay-title]")) {
      el.title = el.dataset.replayTitle;
      delete el.dataset.replayTitle;
      if (!el.classList.contains("mutating")) el.disabled = false;
    }
    applyAccess();
    this.onChange(false);
  }

  showTitle() {
    const f = this.flight;
    const live = state.session?.active ? `the live session (flight ${state.session.flight_id}) keeps running` : "no live session";
    $("replay-title").textContent = `Replay of flight ${f.id} (${f.source}${f.mission_name ? `, ${f.mission_name}` : ""}, `
      + `${f.started_at.replace("T", " ").slice(0, 16)})`;
    $("replay-note").textContent = `${live}; commands are off in replay`;
  }

  /** Disable every control that commands the vehicle, saying why. */
  lockCommands() {
    const reason = `replaying flight ${this.flight?.id}: commands are off (Back to live to command)`;
    for (const el of document.querySelectorAll(COMMAND_CONTROLS)) {
      el.disabled = true;
      if (!("replayTitle" in el.dataset)) el.dataset.replayTitle = el.title ?? "";
      el.title = reason;
    }
    this.onLock?.();
  }

  setPlaying(playing) {
    this.playing = playing && this.active;
    if (this.playing && this.t >= this.tMax) this.seek(this.tMin);
    this.lastNow = null;
    $("btn-replay-play").textContent = this.playing ? "Pause" : "Play";
  }

  /** Jump to time t (s of flight time). */
  seek(t) {
    if (!this.active) return;
    this.t = Math.min(this.tMax, Math.max(this.tMin, t));
    if (!this.covers(this.t)) this.load(this.t).catch((err) => { this.loading = null; toast(`replay: ${err.message}`, true); });
  }

  /** How far ahead of the replay time samples are read, s of flight time. */
  ahead() {
    return Math.min(MAX_AHEAD_S, AHEAD_S * Math.max(1, this.speed / 2));
  }

  covers(t) {
    const lo = Math.max(this.tMin, t - BACK_S + 5), hi = Math.min(this.tMax, t + 2);
    return lo >= this.bufFrom - 1e-9 && hi <= this.bufTo + 1e-9;
  }

  /** Read the samples around t: ahead only when t is inside what is held, else the whole window. */
  async load(t) {
    const generation = ++this.generation;
    const lo = Math.max(this.tMin, t - BACK_S);
    const hi = Math.min(this.tMax, t + this.ahead());
    const extend = t >= this.bufFrom && t <= this.bufTo && lo >= this.bufFrom - 1e-9;
    const from = extend ? this.bufTo : lo;
    const doc = await (this.loading = api.flightSamples(this.flight.id, {
      t_from: from, t_to: hi, columns: this.columns.join(","), max_points: FETCH_POINTS }));
    if (generation !== this.generation) return;   // a later scrub asked for another window
    this.loading = null;
    const rows = toRows(doc);
    if (extend) {
      const keepFrom = upperBound(this.rows, lo - 1e-9);
      this.rows = [...this.rows.slice(keepFrom), ...rows.filter((r) => r.t_s > this.bufTo)];
      this.bufFrom = this.rows.length ? Math.max(lo, this.rows[0].t_s) : lo;
    } else {
      this.rows = rows;
      this.bufFrom = lo;
      this.fedTo = null;   // the plot window is rebuilt from these
    }
    this.bufTo = hi;
  }

  /** Called on each animation frame: advance the clock, read ahead, feed the views. Returns the sample shown. */
  tick(now) {
    if (!this.active) return null;
    if (this.playing && this.lastNow !== null) {
      const next = Math.min(this.tMax, this.t + ((now - this.lastNow) / 1000) * this.speed);
      if (next <= this.bufTo + 1e-9) this.t = next;   // else wait for the samples ahead
      if (this.t >= this.tMax) this.setPlaying(false);
    }
    this.lastNow = this.playing ? now : null;
    if (!this.loading && !this.covers(this.t) || (!this.loading && this.playing && this.bufTo < this.tMax
        && this.bufTo - this.t < this.ahead() / 2)) {
      this.load(this.t).catch((err) => { this.loading = null; toast(`replay: ${err.message}`, true); });
    }
    this.feed();
    if (!this.dragging) $("replay-time").value = String(this.t);
    $("replay-clock").textContent = `t ${this.t.toFixed(2)} s of ${this.tMin.toFixed(1)} to ${this.tMax.toFixed(1)} s`;
    return this.current;
  }

  /** Bring the plot window and the current sample to the replay time: append when playing, rebuild on a scrub. */
  feed() {
    const t = this.t;
    if (!this.rows.length || t < this.bufFrom - 1e-9 || t > this.bufTo + 1e-9) return;
    if (this.fedTo === t) return;
    const end = upperBound(this.rows, t);
    if (this.fedTo !== null && t > this.fedTo && t - this.fedTo <= REBUILD_JUMP_S) {
      const begin = upperBound(this.rows, this.fedTo);
      for (let i = begin; i < end; i++) this.window.push(this.rows[i]);
      if (this.playing) {
        for (const ev of this.events) if (ev.t_s > this.fedTo && ev.t_s <= t) this.toastEvent(ev);
      }
    } else {
      this.window.clear();
      for (let i = upperBound(this.rows, t - BACK_S + 5); i < end; i++) this.window.push(this.rows[i]);
    }
    this.current = end ? this.rows[end - 1] : null;
    this.fedTo = t;
  }

  toastEvent(ev) {
    const { message, ...rest } = ev.data ?? {};
    toast(`replay t ${ev.t_s.toFixed(1)} s: ${ev.kind}${message ? `: ${message}` : Object.keys(rest).length ? ` ${JSON.stringify(rest)}` : ""}`);
  }
}
