// Mission editor: waypoint table (N, E, D), the geofence (fence.js), stored missions, import/export (JSON, .plan, WPL), fly.
import { api, guarded } from "./api.js";
import { emit, on, state } from "./bus.js";
import { FenceEditor } from "./fence.js";
import { $, parseNum, requiredNum, toast } from "./format.js";

/** A stored mission's fields beyond its waypoints and settings (telemetry.missions.EXTRA_FIELDS). */
const EXTRA_KEYS = ["leg_speeds_mps", "holds_s", "loop_to", "geofence", "home", "items"];
/** Those that go with each waypoint, or name one: kept by a save while the waypoint count is unchanged. */
const PER_WAYPOINT_KEYS = ["leg_speeds_mps", "holds_s", "loop_to"];

/** A mission as the GUI edits it, from GET /api/missions/{id} (the project's own JSON format). */
export function fromServer(doc) {
  const extras = Object.fromEntries(EXTRA_KEYS.filter((k) => doc[k] !== undefined && doc[k] !== null).map((k) => [k, doc[k]]));
  return {
    id: doc.id ?? null,
    name: doc.name,
    waypoints: doc.waypoints.map((w) => [...w]),
    guidance: doc.guidance ?? "dynamic",
    u_d_mps: doc.u_d_mps ?? 1,
    switch_radius_m: doc.switch_radius_m ?? 4,
    origin: doc.origin ?? null,
    extras,
    loaded: JSON.stringify(doc.waypoints),
  };
}

/** The extras a save sends back: all of them while the waypoints are as loaded; after an edit the file's
 * items (and home) no longer describe it, and the per-waypoint timeline only while the count is unchanged. */
function keptExtras(m) {
  const extras = m.extras ?? {};
  if (JSON.stringify(m.waypoints) === m.loaded) return extras;
  const sameCount = m.loaded !== undefined && JSON.parse(m.loaded).length === m.waypoints.length;
  return Object.fromEntries(Object.entries(extras).filter(([k]) => k === "geofence" || (sameCount && PER_WAYPOINT_KEYS.includes(k))));
}

/** The mission a session flies (GET /api/session "mission"), with the guidance settings in effect. */
export function fromSession(m) {
  const g = m.guidance ?? {};
  return fromServer({ ...m, guidance: g.law, u_d_mps: g.u_d_mps, switch_radius_m: g.switch_radius_m });
}

/** The mission document the server stores (own JSON format). */
export function toServer(m) {
  const body = {
    name: m.name,
    waypoints: m.waypoints.map((w) => w.map(Number)),
    guidance: m.guidance,
    u_d_mps: m.u_d_mps,
    switch_radius_m: m.switch_radius_m,
  };
  if (m.origin) body.origin = m.origin;
  return { ...body, ...keptExtras(m) };
}

/** The conversion report of the mission's file (its items: label, command, what each became, notes). */
export function renderReport(items) {
  const box = $("mission-report");
  box.hidden = !items?.length;
  if (box.hidden) return;
  const simple = items.filter((it) => typeof it.command === "number");
  const flown = simple.filter((it) => it.flown).length;
  const kept = simple.length - flown;
  $("mission-report-summary").textContent = `${simple.length} items: ${flown} flown, ${kept} kept, not flown`;
  document.querySelector("#mission-report-table tbody").replaceChildren(...items.map((it) => {
    const tr = document.createElement("tr");
    tr.classList.toggle("not-flown", !it.flown);
    tr.classList.toggle("inner", Boolean(it.inner));
    for (const text of [it.label, it.name ?? it.command, it.became, (it.notes ?? []).join("; ")]) {
      const td = document.createElement("td");
      td.textContent = text ?? "";
      tr.append(td);
    }
    return tr;
  }));
}

/** The geodetic origin typed in the mission tab (the GPS base antenna), or null to use the server's. */
export function geodeticOrigin() {
  const lat = parseNum($("tile-lat").value), lon = parseNum($("tile-lon").value);
  return lat !== null && lon !== null ? { lat_deg: lat, lon_deg: lon } : null;
}

export function emptyMission() {
  return { id: null, name: "new mission", waypoints: [], guidance: "dynamic", u_d_mps: 1, switch_radius_m: 4, origin: null };
}

function numberInput(value, onChange) {
  const input = document.createElement("input");
  input.type = "number";
  input.step = "0.1";
  input.value = value;
  input.addEventListener("change", () => {
    const v = parseNum(input.value);
    if (v === null) { input.classList.add("rejected"); return; }
    input.classList.remove("rejected");
    onChange(v);
  });
  return input;
}

/** The mission's numeric settings: input id, mission key, label with its unit (a blank one is refused, never 0). */
const SETTINGS = [["mission-ud", "u_d_mps", "u_d, m/s"], ["mission-radius", "switch_radius_m", "switch radius, m"]];

export class MissionEditor {
  constructor(planView) {
    this.plan = planView;
    this.dirty = false;
    state.mission = emptyMission();
    this.fence = new FenceEditor(planView, () => this.changed());   // the geofence, saved with the mission
    $("btn-wp-add").addEventListener("click", () => this.addWaypoint());
    $("btn-mission-new").addEventListener("click", () => this.load(emptyMission()));
    $("btn-mission-save").addEventListener("click", (e) => guarded(e.target, () => this.save()));
    $("btn-mission-fly").addEventListener("click", (e) => guarded(e.target, () => this.fly()));
    $("btn-mission-export").addEventListener("click", (e) => guarded(e.target, () => this.export()));
    $("mission-import").addEventListener("change", (e) => guarded(null, () => this.import(e.target)));
    $("btn-mission-fit").addEventListener("click", () => this.plan.fit());
    for (const [id, key] of [["mission-name", "name"], ["mission-guidance", "guidance"]]) {
      $(id).addEventListener("change", () => { state.mission[key] = $(id).value; this.changed(); });
    }
    for (const [id] of SETTINGS) {
      $(id).addEventListener("change", () => {
        try { this.readSettings(); } catch (err) { $("mission-status").textContent = err.message; }
      });
    }
    on("sample", (s) => {
      if (s.wp_index !== this.activeIndex) { this.activeIndex = s.wp_index; this.highlightActive(); }
    });
    this.renderTable();
    this.refreshList();
  }

  /** Show `mission` in the editor and both plan views. */
  load(mission) {
    state.mission = mission;
    this.dirty = false;
    for (const [id] of SETTINGS) $(id).classList.remove("rejected");
    $("mission-name").value = mission.name;
    $("mission-guidance").value = mission.guidance;
    $("mission-ud").value = mission.u_d_mps;
    $("mission-radius").value = mission.switch_radius_m;
    this.plan.select(-1);
    this.renderTable();
    renderReport(mission.extras?.items);
    this.plan.fit();
    emit("mission", mission);
  }

  changed() {
    this.dirty = true;
    this.renderStatus();
    this.plan.dirty = true;
    emit("mission", state.mission);
  }

  renderStatus() {
    const m = state.mission;
    $("mission-id").textContent = m.id !== null ? `id ${m.id}${this.dirty ? " (unsaved changes)" : ""}` : "not saved";
  }

  /** Called by the plan view after a click, a drag or a delete there. */
  onPlanEdit() {
    this.renderTable();
    this.changed();
  }

  addWaypoint() {
    const wps = state.mission.waypoints;
    const last = wps[wps.length - 1] ?? [0, 0, -4];
    wps.push([last[0] + 10, last[1], last[2]]);
    this.renderTable();
    this.changed();
  }

  renderTable() {
    const tbody = document.querySelector("#wp-table tbody");
    tbody.replaceChildren(...state.mission.waypoints.map((wp, i) => {
      const tr = document.createElement("tr");
      tr.dataset.index = i;
      if (i === this.plan.selected) tr.classList.add("selected");
      if (i === this.activeIndex) tr.classList.add("active-wp");
      const idx = document.createElement("td");
      idx.textContent = i;
      tr.append(idx);
      for (let k = 0; k < 3; k++) {
        const td = document.createElement("td");
        td.append(numberInput(wp[k], (v) => { wp[k] = v; this.changed(); }));
        tr.append(td);
      }
      const del = document.createElement("button");
      del.textContent = "\u2715";
      del.title = "delete waypoint";
      del.addEventListener("click", () => { state.mission.waypoints.splice(i, 1); this.plan.select(-1); this.renderTable(); this.changed(); });
      const td = document.createElement("td");
      td.append(del);
      tr.append(td);
      tr.addEventListener("focusin", () => this.plan.select(i));
      return tr;
    }));
    this.renderStatus();
  }

  highlightSelected(index) {
    for (const tr of document.querySelectorAll("#wp-table tbody tr")) tr.classList.toggle("selected", Number(tr.dataset.index) === index);
  }

  highlightActive() {
    for (const tr of document.querySelectorAll("#wp-table tbody tr")) tr.classList.toggle("active-wp", Number(tr.dataset.index) === this.activeIndex);
  }

  /** Take u_d and the switch radius from their fields (a change makes the mission dirty); throws on a blank one. */
  readSettings() {
    const m = state.mission;
    const values = SETTINGS.map(([id, , label]) => requiredNum($(id), label));
    if (SETTINGS.every(([, key], i) => m[key] === values[i])) return;
    SETTINGS.forEach(([, key], i) => { m[key] = values[i]; });
    this.changed();
  }

  async save() {
    this.readSettings();
    const m = state.mission;
    const body = toServer(m);
    const res = m.id !== null ? await api.updateMission(m.id, body) : await api.createMission(body);
    if (m.id === null) m.id = res.id;
    m.extras = keptExtras(m);
    m.loaded = JSON.stringify(m.waypoints);
    renderReport(m.extras.items);
    this.dirty = false;
    this.renderStatus();
    $("mission-status").textContent = `saved mission ${m.id} (${m.waypoints.length} waypoints)`;
    toast(`Mission ${m.id} saved`);
    await this.refreshList();
  }

  async open(id) {
    const doc = await api.mission(id);
    const m = fromServer(doc);
    m.id ??= id;
    this.load(m);
    $("mission-status").textContent = `loaded mission ${id}`;
  }

  async fly() {
    this.readSettings();
    if (this.dirty || state.mission.id === null) await this.save();
    await api.flyMission(state.mission.id);
    toast(`Flying mission ${state.mission.id}`);
  }

  async import(input) {
    const file = input.files[0];
    input.value = "";
    if (!file) return;
    try {
      const res = await api.importMission(file, geodeticOrigin());
      const id = res.id;
      await this.refreshList();
      await this.open(id);  // shows its conversion report
      $("mission-status").textContent = `imported ${file.name} as mission ${id} (${res.waypoints} waypoints)`;
    } catch (err) {
      $("mission-status").textContent = `import of ${file.name} rejected: ${err.message}`;
      throw err;
    }
  }

  /** Download the stored mission in the chosen format (saved first when it has unsaved changes). */
  async export() {
    const m = state.mission;
    if (m.id === null || this.dirty) await this.save();
    const format = $("mission-export-format").value;
    try {
      const res = await api.exportMission(m.id, format, geodeticOrigin());
      const a = document.createElement("a");
      a.href = URL.createObjectURL(await res.blob());
      a.download = `${m.name.replace(/[^\w.-]+/g, "_") || "mission"}.${{ json: "json", plan: "plan", wpl: "waypoints" }[format]}`;
      document.body.append(a);
      a.click();
      a.remove();
      setTimeout(() => URL.revokeObjectURL(a.href), 10000);
      $("mission-status").textContent = `exported mission ${m.id} as ${a.download}`;
    } catch (err) {
      $("mission-status").textContent = `export refused: ${err.message}`;
      throw err;
    }
  }

  async refreshList() {
    let items;
    try { items = await api.missions(); } catch { return; }
    const tbody = document.querySelector("#missions-table tbody");
    tbody.replaceChildren(...items.map((it) => {
      const tr = document.createElement("tr");
      for (const text of [it.id, it.name, it.waypoints, it.updated_at.replace("T", " ").slice(0, 19)]) {
        const td = document.createElement("td");
        td.textContent = text ?? "";
        tr.append(td);
      }
      const del = document.createElement("button");
      del.textContent = "Delete";
      del.className = "mutating danger";
      del.disabled = !state.canWrite;
      del.addEventListener("click", (e) => {
        e.stopPropagation();
        guarded(del, async () => {
          await api.deleteMission(it.id);
          if (state.mission.id === it.id) {   // the editor keeps its waypoints, no longer stored
            state.mission.id = null;
            this.changed();
            $("mission-status").textContent = `deleted mission ${it.id}: the editor keeps its waypoints; Save stores them as a new mission`;
          }
          await this.refreshList();
        });
      });
      const td = document.createElement("td");
      td.append(del);
      tr.append(td);
      tr.addEventListener("click", () => guarded(null, () => this.open(it.id)));
      return tr;
    }));
  }
}
