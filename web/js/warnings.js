// The warnings banner: the server's warnings (thrust or servo saturation, GPS lost, low battery, read
// off the samples by server/runtime/warnings.py), link lost, stale joystick (the failsafe holds), and
// the GUI's own (lost focus while streaming, read-only, refused joystick messages).
import { on, state } from "./bus.js";
import { counters } from "./telemetry.js";

const NOTICE_S = 10;   // how long a one-off warning event (a failed command, a lost link) stays up

const eventWarnings = new Map();    // code -> message, from `warning` events (active / cleared)
const notices = new Map();          // text -> expiry (performance.now ms)
const clientWarnings = new Map();   // source -> {text, info} (set by other panels, e.g. the joystick)

/** Another panel sets (or clears with null) its own warning; `info` shows it as a notice, not an alarm. */
export function setClientWarning(source, text, info = false) {
  if (text) clientWarnings.set(source, { text, info }); else clientWarnings.delete(source);
}

/** Follow one telemetry event: warnings start and clear; one-off warnings become timed notices. */
export function takeEvent(ev) {
  if (ev.type !== "event") return;
  const data = ev.data ?? {};
  if (ev.kind === "warning" && data.code) {
    if (data.active) eventWarnings.set(data.code, data.message); else eventWarnings.delete(data.code);
  } else if (data.level === "warning" || ev.kind === "link_lost") {
    notices.set(`${ev.kind.replace(/_/g, " ")}: ${data.message ?? ""}`, performance.now() + NOTICE_S * 1000);
  }
}

/** Everything the banner shows now, as [{text, info}]. */
export function currentWarnings(now = performance.now()) {
  const out = [];
  const session = state.session;
  const ageS = state.latest ? (now - state.latestAt) / 1000 : Infinity;
  const paused = counters.connected && session?.active && session.paused;
  if (!counters.connected) out.push("server unreachable");
  else if (session?.active && !paused && ageS > 1) out.push(`link lost: no sample for ${ageS.toFixed(1)} s`);
  if (session?.link?.failsafe) out.push("stale joystick: setpoints stopped, the failsafe holds height and heading");
  for (const [text, until] of notices) if (until < now) notices.delete(text);
  const server = new Set([...(session?.active ? session.warnings ?? [] : []), ...eventWarnings.values()]);
  const pausedNote = paused ? [{ text: "simulator paused: no samples until Resume", info: true }] : [];
  return [...out, ...server, ...notices.keys()].map((text) => ({ text })).concat(pausedNote, [...clientWarnings.values()]);
}

export function initWarnings() {
  const banner = document.getElementById("warnings");
  on("event", takeEvent);
  on("flight-restart", () => eventWarnings.clear());
  let shown = "";
  setInterval(() => {
    const items = currentWarnings();
    const key = items.map((i) => i.text).join("|");
    if (key === shown) return;
    shown = key;
    banner.replaceChildren(...items.map(({ text, info }) => {
      const span = document.createElement("span");
      span.className = info ? "w info" : "w";
      span.textContent = text;
      return span;
    }));
  }, 250);
}
