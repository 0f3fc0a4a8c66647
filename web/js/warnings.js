// The warnings banner: link lost, stale joystick, thrust or servo saturation, GPS lost, low battery,
// and the warnings the server sends as events.
import { on, state } from "./bus.js";
import { counters } from "./telemetry.js";

const THRUST_MAX_N = 10;       // per thruster (mk2-parameters.md, assumed)
const SERVO_LIMIT_DEG = 90;    // sec 3.2
const LOW_BATTERY_V = { battery_cpu_v: 7.0, battery_motor_v: 10.5 };  // 2S and 3S LiPo at 3.5 V per cell
const SERVER_WARNING_S = 10;

const serverWarnings = new Map();   // text -> expiry (performance.now ms)
const clientWarnings = new Map();   // source -> {text, info} (set by other panels, e.g. the joystick)

/** The warnings that `sample` shows by itself (given the age of the newest sample in s). */
export function sampleWarnings(sample, ageS, sessionActive) {
  const out = [];
  if (!counters.connected) out.push("server unreachable");
  else if (sessionActive && ageS > 1) out.push(`link lost: no sample for ${ageS.toFixed(1)} s`);
  if (state.session?.link?.failsafe) out.push("stale joystick: setpoints stopped, the failsafe holds height and heading");
  if (!sample || ageS > 5) return out;
  const sat = [1, 2, 3, 4].filter((i) => (sample[`thrust${i}_cmd_n`] ?? 0) >= THRUST_MAX_N - 1e-6);
  if (sat.length) out.push(`thrust saturation: thruster ${sat.join(", ")}`);
  const servo = [1, 2, 3, 4].filter((i) => Math.abs(sample[`servo${i}_cmd_deg`] ?? 0) >= SERVO_LIMIT_DEG - 0.05);
  if (servo.length && sample.mode !== "idle") out.push(`servo at its limit: thruster ${servo.join(", ")}`);
  if (sample.gps_sats !== null && sample.gps_sats !== undefined && sample.gps_sats < 4) out.push(`GPS lost: ${sample.gps_sats} satellites`);
  if (sample.north_m === null) out.push("GPS lost: no position");
  for (const [key, limit] of Object.entries(LOW_BATTERY_V)) {
    const v = sample[key];
    if (typeof v === "number" && v < limit) out.push(`low battery: ${key === "battery_cpu_v" ? "CPU" : "motor"} ${v.toFixed(2)} V`);
  }
  return out;
}

/** Text of a server event worth a warning, or null. */
export function eventWarning(event) {
  if (event.type !== "event") return null;
  const kind = String(event.kind ?? "");
  if (!/warn|failsafe|link|error|alarm|saturat|lost/i.test(kind)) return null;
  const data = event.data ?? {};
  const text = data.message ?? data.text ?? data.reason ?? data.detail;
  return text ? `${kind.replace(/_/g, " ")}: ${text}` : kind.replace(/_/g, " ");
}

/** Another panel sets (or clears with null) its own warning; `info` shows it as a notice, not an alarm. */
export function setClientWarning(source, text, info = false) {
  if (text) clientWarnings.set(source, { text, info }); else clientWarnings.delete(source);
}

export function initWarnings(sessionActive) {
  const banner = document.getElementById("warnings");
  on("event", (ev) => {
    const text = eventWarning(ev);
    if (text) serverWarnings.set(text, performance.now() + SERVER_WARNING_S * 1000);
  });
  let shown = "";
  setInterval(() => {
    const now = performance.now();
    for (const [text, until] of serverWarnings) if (until < now) serverWarnings.delete(text);
    const age = state.latest ? (now - state.latestAt) / 1000 : Infinity;
    const items = [...sampleWarnings(state.latest, age, sessionActive(state.session)).map((text) => ({ text })),
      ...clientWarnings.values(), ...[...serverWarnings.keys()].map((text) => ({ text }))];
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
