// The /ws/telemetry client: every sample and event of the running flight, reconnecting when the link drops.
// Messages (server/api/ws.py): {type: "hello", columns, flight_id}, {type: "sample", <flight-log fields>,
// flight_id, seq, t_wall}, {type: "event", kind, t_s, operator, data}.
import { emit, state } from "./bus.js";

let socket = null;
let retryTimer = 0;
export const counters = { samples: 0, events: 0, reconnects: 0, connected: false };

function wsUrl(path) {
  const scheme = location.protocol === "https:" ? "wss:" : "ws:";
  return `${scheme}//${location.host}${path}`;
}

/** Route one WebSocket message: samples to `onSample`, hello and events to `onEvent`. */
export function classify(message, onSample, onEvent) {
  if (message?.type === "sample") onSample(message);
  else if (message?.type) onEvent(message);
}

/**
 * While the yaw-rate loop runs (the sample carries yaw_rate_d_dps), the yaw setpoint is not tracked:
 * blank the last one the sample still carries, so no view shows it as held. Returns the sample.
 */
export function maskYawSetpoint(sample) {
  if (Number.isFinite(sample.yaw_rate_d_dps)) sample.yaw_d_deg = null;
  return sample;
}

function handleSample(sample) {
  maskYawSetpoint(sample);
  const previous = state.latest;
  if (previous && (sample.flight_id !== previous.flight_id || sample.t_s < previous.t_s - 1e-9)) emit("flight-restart", sample);
  state.latest = sample;
  state.latestAt = performance.now();
  counters.samples++;
  emit("sample", sample);
}

function handleEvent(event) {
  counters.events++;
  emit("event", event);
}

/** Open the telemetry stream; it reconnects by itself every second while the server is away. */
export function connectTelemetry() {
  clearTimeout(retryTimer);
  socket = new WebSocket(wsUrl("/ws/telemetry"));
  socket.addEventListener("open", () => { counters.connected = true; emit("telemetry-link", true); });
  socket.addEventListener("message", (ev) => {
    let msg;
    try { msg = JSON.parse(ev.data); } catch { return; }
    classify(msg, handleSample, handleEvent);
  });
  socket.addEventListener("close", () => {
    counters.connected = false;
    emit("telemetry-link", false);
    counters.reconnects++;
    retryTimer = setTimeout(connectTelemetry, 1000);
  });
}

export { wsUrl };
