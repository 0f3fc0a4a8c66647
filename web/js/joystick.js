// Joystick setpoints (sec 4.3.1): the Gamepad API, an on-screen stick and the keyboard feed yaw, forward
// speed and height setpoints, streamed over /ws/control at a fixed rate while the dead-man is held.
import { state } from "./bus.js";
import { getToken } from "./auth.js";
import { $, fmt } from "./format.js";
import { wsUrl } from "./telemetry.js";
import { setClientWarning } from "./warnings.js";

const SETTINGS_KEY = "airship-gs.joystick";
const REFUSED_SHOWN_MS = 1000;   // a refusal this recent shows on the badge
const JOY_KEYS = ["w", "a", "s", "d", "r", "f", "space"];

/** Stick deflection after a dead-zone, rescaled so that it still reaches +-1 at full stick. */
export function applyDeadzone(value, deadzone) {
  const a = Math.abs(value);
  if (a <= deadzone) return 0;
  return Math.sign(value) * Math.min(1, (a - deadzone) / (1 - deadzone));
}

/** Angle in degrees wrapped to (-180, 180]. */
export function wrapDeg(angle) {
  const a = ((angle + 180) % 360 + 360) % 360 - 180;
  return a === -180 ? 180 : a;
}

/** One step of the setpoints from the axes (yaw and height are integrated rates, speed is direct). */
export function stepSetpoints(sp, axes, cfg, dt) {
  return {
    yaw_deg: wrapDeg(sp.yaw_deg + axes.yaw * cfg.yawRate * dt),
    u_mps: axes.speed * cfg.maxSpeed,
    height_m: Math.max(0, sp.height_m + axes.height * cfg.heightRate * dt),
  };
}

/** A drag area whose knob returns to the centre on release; `axes()` gives [x, y] in -1..1 (y up). */
class VirtualStick {
  constructor(el, { vertical = false } = {}) {
    this.el = el;
    this.knob = el.querySelector(".knob");
    this.vertical = vertical;
    this.x = 0; this.y = 0; this.held = false;
    el.addEventListener("pointerdown", (e) => { this.held = true; el.setPointerCapture(e.pointerId); this.move(e); });
    el.addEventListener("pointermove", (e) => { if (this.held) this.move(e); });
    const release = () => { this.held = false; this.x = 0; this.y = 0; this.draw(); };
    el.addEventListener("pointerup", release);
    el.addEventListener("pointercancel", release);
  }

  move(e) {
    const r = this.el.getBoundingClientRect();
    const rx = r.width / 2, ry = r.height / 2;
    let x = this.vertical ? 0 : (e.clientX - r.left - rx) / (rx - 27);
    let y = -(e.clientY - r.top - ry) / (ry - 27);
    const len = Math.hypot(x, y);
    if (len > 1) { x /= len; y /= len; }
    this.x = x; this.y = y;
    this.draw();
  }

  draw() {
    const r = this.el.getBoundingClientRect();
    this.knob.style.left = `${50 + (this.x * (r.width / 2 - 27) / r.width) * 100}%`;
    this.knob.style.top = `${50 - (this.y * (r.height / 2 - 27) / r.height) * 100}%`;
    this.el.classList.toggle("held", this.held);
  }
}

export class Joystick {
  constructor() {
    this.cfg = this.loadSettings();
    this.stick = new VirtualStick($("vstick"));
    this.lever = new VirtualStick($("vheight"), { vertical: true });
    this.keys = new Set();
    this.sp = null;            // setpoints being streamed, null while the dead-man is released
    this.socket = null;
    this.sent = 0;
    this.sentWindow = [];
    this.focused = document.hasFocus();
    for (const input of document.querySelectorAll("[data-joy]")) {
      input.value = this.cfg[input.dataset.joy];
      input.addEventListener("change", () => { this.cfg[input.dataset.joy] = Number(input.value); this.saveSettings(); this.restartTimer(); });
    }
    $("joy-enable").addEventListener("change", () => this.setEnabled($("joy-enable").checked));
    window.addEventListener("keydown", (e) => this.key(e, true));
    window.addEventListener("keyup", (e) => this.key(e, false));
    window.addEventListener("blur", () => this.setFocus(false));
    window.addEventListener("focus", () => this.setFocus(true));
    document.addEventListener("visibilitychange", () => this.setFocus(!document.hidden && document.hasFocus()));
    window.addEventListener("gamepadconnected", (e) => { $("joy-gamepad").textContent = `Gamepad: ${e.gamepad.id}`; });
    window.addEventListener("gamepaddisconnected", () => {
      $("joy-gamepad").textContent = "Gamepad disconnected.";
      if (this.enabled) setClientWarning("gamepad", "stale joystick: gamepad disconnected");
    });
    this.restartTimer();
  }

  loadSettings() {
    const defaults = Object.fromEntries([...document.querySelectorAll("[data-joy]")].map((i) => [i.dataset.joy, Number(i.value)]));
    try { return { ...defaults, ...JSON.parse(localStorage.getItem(SETTINGS_KEY) ?? "{}") }; } catch { return defaults; }
  }

  saveSettings() { localStorage.setItem(SETTINGS_KEY, JSON.stringify(this.cfg)); }

  /** The fixed-rate send loop; it runs only while streaming is enabled. */
  restartTimer() {
    clearInterval(this.timer);
    if (!this.enabled) return;
    const hz = Math.min(50, Math.max(1, this.cfg.sendHz || 20));
    this.dt = 1 / hz;
    this.timer = setInterval(() => this.tick(), 1000 / hz);
  }

  /** W/S, A/D, R/F and Space (the dead-man) anywhere but in a field that takes text; Space never toggles the switch. */
  key(e, down) {
    const k = e.key === " " ? "space" : e.key.toLowerCase();
    if (!JOY_KEYS.includes(k)) return;
    if (k === "space" && e.target === $("joy-enable")) e.preventDefault();
    if (!this.enabled || e.target.closest?.("select, textarea, input:not([type=checkbox]):not([type=radio])")) return;
    e.preventDefault();
    if (down) this.keys.add(k); else this.keys.delete(k);
  }

  setFocus(focused) {
    this.focused = focused;
    if (!focused) this.keys.clear();
    setClientWarning("focus", !focused && this.enabled
      ? "tab lost focus: the joystick is not read and no setpoints are streamed" : null);
  }

  setEnabled(on) {
    this.enabled = on;
    if (on) this.openSocket(); else { this.socket?.close(); this.socket = null; this.sp = null; }
    this.restartTimer();
    this.setFocus(this.focused);
    setClientWarning("gamepad", null);
    this.render(false);
  }

  openSocket() {
    const url = `${wsUrl("/ws/control")}?token=${encodeURIComponent(getToken())}`;
    const socket = new WebSocket(url);
    this.socket = socket;
    socket.addEventListener("open", () => setClientWarning("control", null));
    socket.addEventListener("message", (e) => {   // {type: "hello"} first, then {type: "error", detail} per refusal
      let msg;
      try { msg = JSON.parse(e.data); } catch { return; }
      if (msg.type !== "error") return;
      this.refused = { detail: msg.detail, at: performance.now() };
      setClientWarning("control", `joystick setpoint refused: ${msg.detail}`);
      clearTimeout(this.errorTimer);
      this.errorTimer = setTimeout(() => setClientWarning("control", null), 3000);
    });
    socket.addEventListener("close", (e) => {
      if (this.socket !== socket) return;
      setClientWarning("control", `joystick link closed${e.reason ? `: ${e.reason}` : ""}`);
      this.socket = null;
      if (this.enabled) setTimeout(() => { if (this.enabled && !this.socket) this.openSocket(); }, 1000);
    });
  }

  /** Read every input: axes (after dead-zones) and the dead-man. */
  readInputs() {
    const cfg = this.cfg;
    let yaw = this.stick.x, speed = this.stick.y, height = this.lever.y;
    let deadman = this.stick.held || this.lever.held || this.keys.has("space");
    const pad = [...(navigator.getGamepads?.() ?? [])].find(Boolean);
    if (pad) {
      const ax = (i) => pad.axes[i] ?? 0;
      if (pad.buttons[cfg.deadmanButton]?.pressed) {
        deadman = true;
        yaw = ax(cfg.axisYaw); speed = -ax(cfg.axisSpeed); height = -ax(cfg.axisHeight);
      }
    }
    const key = (plus, minus) => (this.keys.has(plus) ? 1 : 0) - (this.keys.has(minus) ? 1 : 0);
    yaw += key("d", "a"); speed += key("w", "s"); height += key("r", "f");
    const clamp = (v) => Math.max(-1, Math.min(1, v));
    return {
      deadman,
      axes: { yaw: applyDeadzone(clamp(yaw), cfg.deadzone), speed: applyDeadzone(clamp(speed), cfg.deadzone),
        height: applyDeadzone(clamp(height), cfg.deadzone) },
    };
  }

  tick() {
    if (!this.enabled) return;
    const { deadman, axes } = this.readInputs();
    const streaming = deadman && this.focused && this.socket?.readyState === WebSocket.OPEN;
    if (!streaming) { this.sp = null; this.render(deadman); return; }
    if (!this.sp) {
      const s = state.latest ?? {};
      const pick = (a, b) => (Number.isFinite(s[a]) ? s[a] : Number.isFinite(s[b]) ? s[b] : 0);
      this.sp = { yaw_deg: pick("yaw_d_deg", "yaw_deg"), u_mps: 0, height_m: pick("height_d_m", "height_m") };
    }
    this.sp = stepSetpoints(this.sp, axes, this.cfg, this.dt);
    this.socket.send(JSON.stringify({ ...this.sp, yaw_rate_dps: null }));   // the stick steers the yaw loop, not the yaw-rate loop
    this.sent++;
    const now = performance.now();
    this.sentWindow.push(now);
    while (this.sentWindow[0] < now - 1000) this.sentWindow.shift();
    this.render(deadman);
  }

  render(deadman) {
    const badge = $("joy-state");
    const refused = this.sp && this.refused && performance.now() - this.refused.at < REFUSED_SHOWN_MS;
    const text = !this.enabled ? "off" : !this.focused ? "paused: tab not focused"
      : !this.socket || this.socket.readyState !== WebSocket.OPEN ? "connecting"
        : refused ? "refused by the server" : this.sp ? "streaming" : "dead-man released";
    badge.textContent = text;
    badge.title = refused ? this.refused.detail : "";
    badge.className = `badge ${text === "streaming" ? "ok" : refused ? "bad" : this.enabled ? "warn" : ""}`;
    $("joy-rate").textContent = this.sp ? `${this.sentWindow.length} setpoints/s` : "";
    $("joy-deadman").textContent = deadman ? "held" : "released";
    $("joy-yaw").textContent = this.sp ? `${fmt(this.sp.yaw_deg, 1)} deg` : "\u2013";
    $("joy-u").textContent = this.sp ? `${fmt(this.sp.u_mps, 2)} m/s` : "\u2013";
    $("joy-h").textContent = this.sp ? `${fmt(this.sp.height_m, 2)} m` : "\u2013";
  }
}
