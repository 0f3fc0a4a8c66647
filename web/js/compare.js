// Compare flights: two or more stored flights picked in the Flights list, their chosen columns overlaid on one
// time axis (aligned at their starts), their gain snapshots side by side with the differences marked, their
// mission metrics in one table (GET /api/flights/{id}/metrics), and a flight's gains copied to the pending gains.
import uPlot from "../vendor/uPlot.esm.js";
import { api, guarded } from "./api.js";
import { NUMERIC_COLUMNS, PALETTE } from "./customplots.js";
import { $, duration, fmt } from "./format.js";
import { flatten } from "./gains.js";

const DASHES = [undefined, [6, 4], [2, 3], [10, 3, 2, 3]];
const COMPARE_POINTS = 3000;   // per flight: decimated by the server, keeping peaks

function td(text, cls) {
  const el = document.createElement("td");
  el.textContent = text ?? "";
  if (cls) el.className = cls;
  return el;
}

/** Rows {path, values: [per flight], differ} of the flights' flattened gain snapshots, every path of any of them. */
export function gainRows(snapshots) {
  const flat = snapshots.map((g) => flatten(g));
  const paths = [...new Set(flat.flatMap((f) => Object.keys(f)))].sort();
  return paths.map((path) => {
    const values = flat.map((f) => (path in f ? f[path] : null));
    return { path, values, differ: new Set(values.map((v) => (v === null ? "none" : String(v)))).size > 1 };
  });
}

export class ComparePanel {
  /**
   * @param picked      () => the ids of the flights picked to compare
   * @param copyGains   async (flatGains, flightId) => the gains put in the pending gains
   */
  constructor({ picked, copyGains }) {
    this.picked = picked;
    this.copyGains = copyGains;
    this.plot = null;
    this.flights = [];
    const select = $("compare-columns");
    select.replaceChildren(...NUMERIC_COLUMNS.filter((c) => c !== "t_s").map((c) => new Option(c, c, false, c === "height_m")));
    $("btn-compare").addEventListener("click", (e) => guarded(e.target, () => this.compare()));
    for (const el of [select, $("compare-align")]) {
      el.addEventListener("change", () => { if (this.flights.length) guarded(null, () => this.drawPlot()); });
    }
    this.update();
  }

  /** The Compare button, disabled with the reason until two or more flights are picked. */
  update() {
    const ids = this.picked();
    const reason = ids.length < 2 ? "pick two or more flights in the list (compare column)" : "";
    $("btn-compare").disabled = Boolean(reason);
    $("compare-reason").textContent = reason || `flights ${ids.join(", ")}`;
  }

  async compare() {
    const ids = this.picked();
    this.flights = await Promise.all(ids.map(async (id) => ({
      id, flight: await api.flight(id), metrics: await api.flightMetrics(id) })));
    $("compare-result").hidden = false;
    this.renderMetrics();
    this.renderGains();
    await this.drawPlot();
  }

  renderMetrics() {
    $("compare-metrics").querySelector("tbody").replaceChildren(...this.flights.map(({ id, flight, metrics }) => {
      const tr = document.createElement("tr");
      tr.dataset.id = id;
      tr.append(td(id), td(flight.started_at.replace("T", " ").slice(0, 16)), td(flight.mission_name ?? ""),
        td(duration(metrics.time_s)), td(fmt(metrics.xtrack_max_m, 2)), td(fmt(metrics.xtrack_rms_m, 2)),
        td(fmt(metrics.energy_ns, 1)));
      return tr;
    }));
  }

  renderGains() {
    const table = $("compare-gains");
    const head = document.createElement("tr");
    head.append(td("gain"));
    for (const { id, flight } of this.flights) {
      const th = document.createElement("th");
      const copy = document.createElement("button");
      copy.textContent = "Copy these gains to the pending gains";
      copy.className = "compare-copy small";
      copy.dataset.id = id;
      copy.addEventListener("click", (e) => guarded(e.target, () => this.copyGains(flatten(flight.gains), id)));
      th.append(`flight ${id} `, copy);
      head.append(th);
    }
    table.querySelector("thead").replaceChildren(head);
    const rows = gainRows(this.flights.map((f) => f.flight.gains));
    table.querySelector("tbody").replaceChildren(...rows.map(({ path, values, differ }) => {
      const tr = document.createElement("tr");
      tr.dataset.path = path;
      if (differ) tr.classList.add("diff");
      tr.append(td(path), ...values.map((v) => td(v === null ? "\u2013" : String(v), differ ? "diff" : "")));
      return tr;
    }));
    $("compare-gains-note").textContent = rows.some((r) => r.differ)
      ? `${rows.filter((r) => r.differ).length} value(s) differ (marked)` : "the gain snapshots are the same";
  }

  /** The chosen columns of every flight on one time axis, each flight's time from its own start, or from when
   * it first flew to a waypoint past the first (wp_index 1; its start when it never did, as the title says). */
  async drawPlot() {
    const columns = [...$("compare-columns").selectedOptions].map((o) => o.value);
    const container = $("compare-plot");
    this.plot?.destroy();
    this.plot = null;
    container.replaceChildren();
    if (!columns.length) return;
    const atWaypoint = $("compare-align").value === "first_waypoint";
    const tables = [], unaligned = [];
    const series = [{ label: atWaypoint ? "t from the first waypoint, s" : "t from start, s",
      value: (u, v) => (v == null ? "-" : v.toFixed(2)) }];
    for (const [fi, { id, metrics }] of this.flights.entries()) {
      const doc = await api.flightSamples(id, { columns: columns.join(","), max_points: COMPARE_POINTS });
      let t0 = doc.data.t_s[0] ?? 0;
      if (atWaypoint && Number.isFinite(metrics.first_waypoint_s)) t0 = metrics.first_waypoint_s;
      else if (atWaypoint) unaligned.push(id);
      tables.push([doc.data.t_s.map((t) => t - t0), ...columns.map((c) => doc.data[c])]);
      columns.forEach((c, ci) => series.push({
        label: `#${id} ${c}`, stroke: PALETTE[fi % PALETTE.length], dash: DASHES[ci % DASHES.length], width: 1.5,
        spanGaps: true, points: { show: false }, value: (u, v) => (v == null ? "-" : v.toFixed(2)) }));
    }
    const data = uPlot.join(tables);
    this.aligned = data;
    const width = Math.max(300, container.clientWidth - 4);
    const aligned = !atWaypoint ? "aligned at the flights' starts" : `aligned at the first waypoint${
      unaligned.length ? ` (at the start: flight ${unaligned.join(", ")}, no waypoint reached)` : ""}`;
    this.plot = new uPlot({ title: `${columns.join(", ")}, ${aligned}`, width, height: 220,
      scales: { x: { time: false } }, series, cursor: { sync: { key: "compare" } }, legend: { live: true } }, data, container);
  }
}
