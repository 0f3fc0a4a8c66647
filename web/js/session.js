// Connection panel (source, connect, stop, link status), mode selector and simulator controls.
import { api, guarded } from "./api.js";
import { emit, on, state } from "./bus.js";
import { $, fmt, parseNum, requiredNum, toast } from "./format.js";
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

/** The number fields commands read (by input id): their label, and for manual mode the sample field of the applied value. */
const FIELDS = {
  "manual-thrust": { label: "Constant thrust level (manual)", applied: "thrust1_cmd_n", unit: "N" },
  "manual-servo": { label: "Manual servo angle", applied: "servo1_cmd_deg", unit: "deg" },
  "frozen-average": { label: "Frozen: average over" },
  "sim-wind-speed": { label: "Wind speed" },
  "sim-wind-from": { label: "Wind from" },
};

/** The number typed in a field; a blank or invalid one marks the field and throws, naming it (nothing is sent). */
const fieldNum = (id) => requiredNum($(id), FIELDS[id].label);

/** The body of PUT /api/session/mode for `mode`, with what manual and frozen need. */
export function modeBody(mode) {
  const body = { mode };
  if (mode === "manual") {
    const thrust = fieldNum("manual-thrust"), servo = fieldNum("manual-servo");
    body.thrust_n = [thrust, thrust, thrust, thrust];
    body.servo_deg = [servo, servo, servo, servo];
  }
  if (mode === "frozen") body.average_s = fieldNum("frozen-average");
  return body;
}

/** In manual mode, an edited thrust or servo field is pending (highlighted) until Manual applies it. */
function renderManualPending(mode, sample) {
  const notes = [];
  for (const id of ["manual-thrust", "manual-servo"]) {
    const input = $(id);
    const { applied: field, unit } = FIELDS[id];
    const applied = mode === "manual" ? sample?.[field] : null;
    const v = parseNum(input.value);
    const pending = Number.isFinite(applied) && (v === null || Math.abs(v - applied) > 1e-3);
    input.classList.toggle("pending", pending);
    notes.push(pending ? `${fmt(applied, 2)} ${unit} applied` : null);
  }
  $("manual-note").textContent = notes.some(Boolean)
    ? `Pending (${notes.filter(Boolean).join(", ")}): press Manual to apply the edited value.` : "";
}

/** Show `value` in a select, adding an option for it when it has none (e.g. a 0.5x time warp set elsewhere). */
function selectValue(select, value, label = value) {
  const text = String(value);
  if (![...select.options].some((o) => o.value === text)) select.append(new Option(label, text));
  select.value = text;
}

/** Show how the running session was started and its simulator's wind, e.g. after a reload (once per flight). */
function showSessionSource(s) {
  const mav = s.source === "mavlink";
  $("source-kind").value = mav ? "mavlink" : "sim";
  $("source-kind").dispatchEvent(new Event("change"));
  if (mav) {
    $("mavlink-url").value = s.source_detail ?? "";
    if (s.link?.guidance?.where) $("mavlink-guidance").value = s.link.guidance.where;
  }
  if (s.sim) {
    selectValue($("sim-preset"), s.sim.preset);
    $("sim-sensors").value = s.sim.sensors;
    $("sim-wind-speed").value = s.sim.wind.speed_mps;
    $("sim-wind-from").value = s.sim.wind.from_deg;
  }
}

function renderLink() {
  const badge = $("link-status");
  const age = state.latest ? (performance.now() - state.latestAt) / 1000 : Infinity;
  const active = Boolean(state.session?.active);
  let text, cls;
  if (!counters.connected) { text = "server unreachable"; cls = "bad"; }
  else if (!active && age > 1) { text = "no session"; cls = "warn"; }
  else if (active && state.session.paused) { text = "paused"; cls = "warn"; }
  else if (age > 1) { text = "link lost"; cls = "bad"; }
  else if (age > 0.2) { text = "link slow"; cls = "warn"; }
  else { text = "link ok"; cls = "ok"; }
  badge.textContent = text;
  badge.className = `badge ${cls}`;
  $("link-age").textContent = Number.isFinite(age) ? `newest sample ${age < 10 ? age.toFixed(2) : age.toFixed(0)} s ago` : "";
}

/** The mode of the running session (its newest sample's, or the polled one); null without a session. */
function currentMode(sample) {
  const s = state.session;
  if (!s?.active) return null;
  return (sample?.flight_id === s.flight_id ? sample.mode : null) ?? s.mode ?? null;
}

function renderMode(sample) {
  const mode = currentMode(sample);
  const holding = state.session?.link?.modes?.holding ? " (holding)" : "";  // a MAVLink vehicle's HOLD
  $("current-mode").textContent = mode ? `${MODE_LABEL[mode] ?? mode}${holding}` : "-";
  for (const b of document.querySelectorAll("#mode-buttons button")) b.classList.toggle("active", b.dataset.mode === mode);
  $("active-controller").textContent = activeController(mode, state.flown?.guidance,
                                                        state.session?.link?.guidance?.where);
  renderManualPending(mode, sample);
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
  for (const id of Object.keys(FIELDS)) {
    $(id).addEventListener("input", () => { $(id).classList.remove("rejected"); renderManualPending(currentMode(state.latest), state.latest); });
  }
  for (const [id, paused] of [["btn-sim-pause", true], ["btn-sim-resume", false]]) {   // the link badge says paused at once
    $(id).addEventListener("click", (e) => guarded(e.target, async () => { await api.setSim({ paused }); await refreshSession(); }));
  }
  $("sim-warp").addEventListener("change", (e) => guarded(null, () => api.setSim({ time_warp: Number(e.target.value) })));
  $("btn-sim-wind").addEventListener("click", (e) => guarded(e.target, () => api.setSim({
    wind: { speed_mps: fieldNum("sim-wind-speed"), from_deg: fieldNum("sim-wind-from") },
  })));
  let shownFlight = null;
  on("session", (s) => {
    $("sim-controls").hidden = Boolean(s && s.source && s.source !== "sim");
    if (s?.active && s.flight_id !== shownFlight) showSessionSource(s);
    if (s) shownFlight = s.active ? s.flight_id : null;   // (a failed poll, s null, changes nothing)
    if (s?.active && Number.isFinite(s.warp) && document.activeElement !== $("sim-warp")) {
      selectValue($("sim-warp"), s.warp, `${s.warp}x`);   // the warp running, also when set elsewhere
    }
    renderMode(state.latest);
  });
  refreshSession();
  setInterval(refreshSession, 1000);
  setInterval(renderLink, 250);
  return { renderMode, refreshSession };
}
