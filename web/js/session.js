// Connection panel (source, connect, stop, link status), mode selector and simulator controls.
import { api, guarded } from "./api.js";
import { emit, on, state } from "./bus.js";
import { $, parseNum, toast } from "./format.js";
import { counters } from "./telemetry.js";

const MODE_LABEL = { idle: "idle", manual: "manual", closed_loop: "closed loop", frozen: "frozen", waypoint: "waypoint" };

/** The controller that acts in each mode (Fig 4-2's "active controller"); `where` is "ground"
 * when the ground station's guidance flies a MAVLink vehicle by setpoints. */
export function activeController(mode, guidance, where) {
  switch (mode) {
    case "idle": return "thrusters idle";
    case "manual": return "open loop: constant thrust";
    case "closed_loop": return "LLC: five PID loops";
    case "frozen": return "frozen thrusts (averaged)";
    case "waypoint": {
      const law = `HLC ${guidance === "ghost" ? "ghost-vehicle" : "dynamics-based"} guidance`;
      return where === "ground" ? `${law} here, by setpoints + vehicle's LLC` : `${law} + LLC`;
    }
    default: return "";
  }
}

/** Poll GET /api/session (status, link health, counters) every second. */
async function refreshSession() {
  try {
    state.session = await api.session();
  } catch {
    state.session = null;
  }
  emit("session", state.session);
}

/** The body of PUT /api/session/mode for `mode`, with what manual and frozen need. */
export function modeBody(mode) {
  const body = { mode };
  if (mode === "manual") {
    const thrust = parseNum($("manual-thrust").value) ?? 0;
    const servo = parseNum($("manual-servo").value) ?? 0;
    body.thrust_n = [thrust, thrust, thrust, thrust];
    body.servo_deg = [servo, servo, servo, servo];
  }
  if (mode === "frozen") body.average_s = parseNum($("frozen-average").value) ?? 5;
  return body;
}

function renderLink() {
  const badge = $("link-status");
  const age = state.latest ? (performance.now() - state.latestAt) / 1000 : Infinity;
  const active = Boolean(state.session?.active);
  let text, cls;
  if (!counters.connected) { text = "server unreachable"; cls = "bad"; }
  else if (!active && age > 1) { text = "no session"; cls = "warn"; }
  else if (age > 1) { text = "link lost"; cls = "bad"; }
  else if (age > 0.2) { text = "link slow"; cls = "warn"; }
  else { text = "link ok"; cls = "ok"; }
  badge.textContent = text;
  badge.className = `badge ${cls}`;
  $("link-age").textContent = Number.isFinite(age) ? `newest sample ${age < 10 ? age.toFixed(2) : age.toFixed(0)} s ago` : "";
}

function renderMode(sample) {
  const mode = sample?.mode ?? state.session?.mode ?? null;
  $("current-mode").textContent = mode ? (MODE_LABEL[mode] ?? mode) : "-";
  for (const b of document.querySelectorAll("#mode-buttons button")) b.classList.toggle("active", b.dataset.mode === mode);
  $("active-controller").textContent = activeController(mode, state.flown?.guidance,
                                                        state.session?.link?.guidance?.where);
}

export function initSession() {
  $("source-kind").addEventListener("change", () => {
    const mav = $("source-kind").value === "mavlink";
    $("mavlink-url").hidden = !mav;
    $("mavlink-guidance").hidden = !mav;
    $("sim-preset").hidden = mav;
    $("sim-sensors").hidden = mav;
  });
  $("btn-connect").addEventListener("click", (e) => guarded(e.target, async () => {
    const body = $("source-kind").value === "mavlink"
      ? { source: "mavlink", url: $("mavlink-url").value.trim(), guidance: $("mavlink-guidance").value }
      : { source: "sim", preset: $("sim-preset").value, sensors: $("sim-sensors").value };
    await api.startSession(body);
    toast("Session started");
    await refreshSession();
  }));
  $("btn-stop").addEventListener("click", (e) => guarded(e.target, async () => {
    await api.stopSession();
    toast("Session stopped: the flight is completed");
    await refreshSession();
  }));
  for (const b of document.querySelectorAll("#mode-buttons button")) {
    b.addEventListener("click", () => guarded(b, async () => {
      await api.setMode(modeBody(b.dataset.mode));
      toast(`Mode: ${MODE_LABEL[b.dataset.mode]}`);
    }));
  }
  $("btn-sim-pause").addEventListener("click", (e) => guarded(e.target, () => api.setSim({ paused: true })));
  $("btn-sim-resume").addEventListener("click", (e) => guarded(e.target, () => api.setSim({ paused: false })));
  $("sim-warp").addEventListener("change", (e) => guarded(null, () => api.setSim({ time_warp: Number(e.target.value) })));
  $("btn-sim-wind").addEventListener("click", (e) => guarded(e.target, () => api.setSim({
    wind: { speed_mps: parseNum($("sim-wind-speed").value) ?? 0, from_deg: parseNum($("sim-wind-from").value) ?? 0 },
  })));
  on("session", (s) => {
    $("sim-controls").hidden = Boolean(s && s.source && s.source !== "sim");
    renderMode(state.latest);
  });
  refreshSession();
  setInterval(refreshSession, 1000);
  setInterval(renderLink, 250);
  return { renderMode };
}
