// Wires the panels together and runs the one animation-frame loop that draws everything.
import { api, guarded } from "./api.js";
import { initAuth } from "./auth.js";
import { on, state } from "./bus.js";
import { parseCsv, rowsOf } from "./csv.js";
import { ComparePanel } from "./compare.js";
import { CustomPlots, NUMERIC_COLUMNS } from "./customplots.js";
import { FlightsPanel } from "./flights.js";
import { $, toast } from "./format.js";
import { GainsPanel } from "./gains.js";
import { Joystick } from "./joystick.js";
import { fromSession, MissionEditor } from "./mission.js";
import { PlanView } from "./planview.js";
import { LivePlots, PLOT_COLUMNS } from "./plots.js";
import { drawThrusters, renderReadouts } from "./readouts.js";
import { Replay } from "./replay.js";
import { SampleWindow } from "./samples.js";
import { initSession } from "./session.js";
import { connectTelemetry, maskYawSetpoint } from "./telemetry.js";
import { initWarnings } from "./warnings.js";

const WINDOW_CAPACITY = 120 * 50 + 500;   // the longest plot window at 50 Hz
const READOUT_PERIOD_MS = 100;            // readouts: 10 Hz is as fast as anyone reads

initAuth();
const { renderMode, refreshSession } = initSession();
initWarnings();

// every numeric column: the plots the user adds may draw any of them
const samples = new SampleWindow([...new Set([...PLOT_COLUMNS, "north_m", "east_m", "yaw_rate_d_dps", ...NUMERIC_COLUMNS])], WINDOW_CAPACITY);
on("sample", (s) => samples.push(s));
/** Replay of a stored flight: while it runs, the Fly view reads its window and sample instead of the live ones. */
const READOUT_COLUMNS = [...document.querySelectorAll("#readouts [data-r]")].map((el) => el.dataset.r);
const THRUSTER_COLUMNS = [1, 2, 3, 4].flatMap((i) => [`thrust${i}_n`, `thrust${i}_cmd_n`, `servo${i}_deg`, `servo${i}_cmd_deg`]);
const replay = new Replay(samples.columns, WINDOW_CAPACITY, { fetched: [...READOUT_COLUMNS, ...THRUSTER_COLUMNS, "wp_index"], onChange: (replaying) => {
  plots.window = replaying ? replay.window : samples;
  plots.redrawAll();
  document.querySelector(".fly-plots h3").textContent = replaying ? "Replay plots" : "Live plots";
  livePlan.dirty = true;
  if (replaying) livePlan.fit();
  flyCustom.drawnVersion = -1;
} });
replay.onLock = () => { if ($("joy-enable").checked) { $("joy-enable").checked = false; joystick.setEnabled(false); } };
const viewed = () => (replay.active ? replay.window : samples);
on("flight-restart", () => { samples.clear(); livePlan.dirty = true; });

const tileSettings = () => ({ url: $("tile-url").value.trim(), lat: parseFloat($("tile-lat").value), lon: parseFloat($("tile-lon").value) });
const trail = (from) => ({ north: from.tail(["north_m"], 120)[0], east: from.tail(["east_m"], 120)[0] });
/** What a plan view shows: the live one the mission being flown, the editor the mission being edited. */
const planSource = (missionOf, replayed = false) => (withTrail) => {
  const mission = missionOf();
  const inReplay = replayed && replay.active;
  const flying = inReplay ? Boolean(mission) : mission && state.flown && mission.id === state.flown.id;
  const sample = inReplay ? replay.current : state.latest;
  return {
    mission, sample, activeIndex: flying ? sample?.wp_index ?? -1 : -1,
    trail: withTrail ? trail(inReplay ? replay.window : samples) : null, tiles: withTrail ? tileSettings() : null,
  };
};

const livePlan = new PlanView($("plan-live"), { source: planSource(() => (replay.active ? replay.mission : state.flown ?? state.mission), true) });
livePlan.follow = $("plan-follow").checked;
$("plan-follow").addEventListener("change", () => { livePlan.follow = $("plan-follow").checked; livePlan.dirty = true; });
$("btn-plan-fit").addEventListener("click", () => { $("plan-follow").checked = false; livePlan.follow = false; livePlan.fit(); });
$("btn-trail-clear").addEventListener("click", () => { viewed().clear(); livePlan.dirty = true; });

let editor;
const editPlan = new PlanView($("plan-edit"), {
  source: planSource(() => state.mission),
  editable: true,
  onEdit: () => editor.onPlanEdit(),
  onSelect: (i) => editor?.highlightSelected(i),
});
editor = new MissionEditor(editPlan);
on("mission", () => { livePlan.dirty = true; editPlan.dirty = true; });

/** Follow the mission the running session flies (GET /api/session "mission"): after a reload, a reconnect, a new mission. */
let flownKey = "null";
function showFlownMission(session) {
  const mission = session?.active ? session.mission ?? null : null;
  const key = JSON.stringify(mission);
  if (key === flownKey) return;
  flownKey = key;
  state.flown = mission ? fromSession(mission) : null;
  livePlan.dirty = true;
  editPlan.dirty = true;
}
on("session", showFlownMission);
/** Fill the plot window with the flight's recent past from its log, so the plots are full at once. */
async function backfill(flightId) {
  const session = await api.session();
  if (!session.active || session.flight_id !== flightId) return;
  const from = Math.max(0, session.t_s - WINDOW_CAPACITY / 50);
  const res = await fetch(api.flightCsvUrl(flightId, { columns: samples.columns.join(","), t_from: from.toFixed(2) }));
  if (!res.ok) return;
  const firstLive = samples.length ? samples.data.t_s[samples.start] : Infinity;
  samples.prepend(rowsOf(parseCsv(await res.text())).filter((s) => s.t_s < firstLive).map(maskYawSetpoint));
  livePlan.dirty = true;   // the trail grew backwards even if the airship stands still
}

on("event", (ev) => {
  if (ev.type === "hello" && ev.flight_id) backfill(ev.flight_id).catch(() => {});
  else if (ev.type === "event" && ev.kind === "mission") refreshSession();
  else if (ev.type === "event" && ev.kind === "params_changed") gains.refresh();  // e.g. a vehicle's reboot
});
for (const id of ["tile-url", "tile-lat", "tile-lon"]) $(id).addEventListener("change", () => { editPlan.dirty = true; livePlan.dirty = true; });

const plots = new LivePlots($("plots"), samples, { pauseButton: $("btn-plot-pause"), windowSelect: $("plot-window") });
const gains = new GainsPanel();
/** The plots the user adds to the Fly view: the plot window's samples (live or replayed), any columns. */
const flyCustom = new CustomPlots($("fly-custom-plots"), { scope: "fly", syncKey: () => "airship", load: (columns) => {
  const [t, ...cols] = viewed().tail(["t_s", ...columns], plots.seconds);
  return Object.fromEntries([["t_s", t], ...columns.map((c, i) => [c, cols[i]])]);
} });
const flights = new FlightsPanel();
const joystick = new Joystick();
const compare = new ComparePanel({ picked: () => [...flights.compareIds], copyGains: async (flat, id) => {
  if (!(await gains.refresh())) throw new Error("no session is running: start one to have pending gains");
  let loaded = 0;
  for (const [path, v] of Object.entries(flat)) {
    const input = gains.inputs.get(path);
    if (input) { input.value = v; gains.markPending(input); loaded++; }
  }
  document.querySelector("#tabs button[data-tab=tune]").click();
  toast(`Gains of flight ${id} loaded as pending values (${loaded}): review, then apply`);
} });
flights.onComparePick = () => compare.update();
$("btn-flight-replay").addEventListener("click", (e) => guarded(e.target, async () => {
  if (flights.selected === null) return;
  await replay.start(flights.selected);
  document.querySelector("#tabs button[data-tab=fly]").click();
}));
on("session", () => { if (replay.active) replay.showTitle(); });

// tabs
let flyVisible = true;
for (const tab of document.querySelectorAll("#tabs button")) {
  tab.addEventListener("click", () => {
    flyVisible = tab.dataset.tab === "fly";
    for (const t of document.querySelectorAll("#tabs button")) t.setAttribute("aria-selected", String(t === tab));
    for (const panel of document.querySelectorAll("main > .tab")) panel.hidden = panel.id !== `tab-${tab.dataset.tab}`;
    if (tab.dataset.tab === "tune") gains.refresh();
    if (tab.dataset.tab === "flights") flights.refresh().catch(() => {});
    if (tab.dataset.tab === "mission") { editor.refreshList(); editPlan.dirty = true; }
    livePlan.dirty = true;
    plots.resize();
  });
}

// One animation-frame loop: each view draws at most once per frame, and only when something changed.
let drawnSample = null;
let readoutsAt = 0;
let readoutsDue = false;
export const frameStats = { frames: 0, work: new Float64Array(4096) };   // ms of work per frame, a ring
function frame(now) {
  const started = performance.now();
  const replayed = replay.tick(now);
  const shown = replay.active ? replayed : state.latest;
  const fresh = shown !== drawnSample;
  drawnSample = shown;
  if (fresh) readoutsDue = true;   // drawn at the next readout period even if no newer sample comes (a paused replay)
  plots.render(now);
  flyCustom.render(now, viewed().version);
  livePlan.render(fresh);
  editPlan.render(fresh);
  flights.render();
  if (readoutsDue && now - readoutsAt >= READOUT_PERIOD_MS) {
    readoutsAt = now;
    readoutsDue = false;
    renderMode(state.latest);   // the live vehicle's mode, in replay too
    if (flyVisible) {
      renderReadouts($("readouts"), shown);
      drawThrusters($("thrusters"), shown);
    }
  }
  frameStats.work[frameStats.frames++ % frameStats.work.length] = performance.now() - started;
  requestAnimationFrame(frame);
}
drawThrusters($("thrusters"), null);
renderReadouts($("readouts"), null);
requestAnimationFrame(frame);
connectTelemetry();
window.airshipGs = { state, samples, plots, frameStats, livePlan, editPlan, flights, replay, flyCustom, compare, gains };   // for tests and the console
