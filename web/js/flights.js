// Past flights: the list (status, duration, mission), one flight's events and plots, CSV download by column,
// and the model's calibration from the flight (calibrate.js).
import { api, guarded } from "./api.js";
import { CalibratePanel } from "./calibrate.js";
import { CustomPlots } from "./customplots.js";
import { $, duration, parseNum } from "./format.js";
import { parseCsv } from "./csv.js";
import { fromServer } from "./mission.js";
import { PlanView } from "./planview.js";
import { makePlot, PLOT_COLUMNS, PLOT_DEFS } from "./plots.js";

/** The header row of a flight's CSV, read from the first chunk of the stream only. */
async function csvHeader(id) {
  const res = await fetch(api.flightCsvUrl(id));
  if (!res.ok) throw new Error(`log.csv: HTTP ${res.status}`);
  const reader = res.body.getReader();
  const decoder = new TextDecoder();
  let text = "";
  while (!text.includes("\n")) {
    const { value, done } = await reader.read();
    if (done) break;
    text += decoder.decode(value, { stream: true });
  }
  reader.cancel();
  return text.split(/\r?\n/)[0].split(",").filter(Boolean);
}

function td(text) {
  const el = document.createElement("td");
  el.textContent = text ?? "";
  return el;
}

export class FlightsPanel {
  constructor() {
    this.selected = null;
    this.compareIds = new Set();   // flights picked to compare, in the order picked
    this.plots = [];
    this.track = { mission: null, sample: null, trail: null };
    this.plan = new PlanView($("flight-plan"), { source: () => ({ ...this.track, activeIndex: -1, tiles: null }) });
    $("btn-flights-refresh").addEventListener("click", (e) => guarded(e.target, () => this.refresh()));
    $("flights-status").addEventListener("change", () => guarded(null, () => this.refresh()));
    $("btn-cols-all").addEventListener("click", () => this.checkAll(true));
    $("btn-cols-none").addEventListener("click", () => this.checkAll(false));
    for (const id of ["csv-from", "csv-to"]) $(id).addEventListener("input", () => this.updateLink());
    $("csv-columns").addEventListener("change", () => this.updateLink());
    this.calibrate = new CalibratePanel();
    /** The plots the user adds, of any columns of the flight open (decimated keeping peaks, by the server). */
    this.custom = new CustomPlots($("flight-custom-plots"), {
      scope: "flights", syncKey: () => `flight-${this.selected}`,
      load: async (columns) => (this.selected === null ? {}
        : (await api.flightSamples(this.selected, { columns: columns.join(","), max_points: 4000 })).data),
    });
  }

  async refresh() {
    const items = await api.flights($("flights-status").value);
    $("flights-table").querySelector("tbody").replaceChildren(...items.map((f) => {
      const tr = document.createElement("tr");
      tr.dataset.id = f.id;
      if (f.id === this.selected) tr.classList.add("selected");
      tr.append(td(f.id), td(f.started_at.replace("T", " ").slice(0, 16)), td(f.status),
        td(duration(f.duration_s)), td(f.source), td(f.mission_name ?? ""), this.compareCell(f.id));
      tr.addEventListener("click", () => guarded(null, () => this.open(f.id)));
      return tr;
    }));
  }

  /** The row's "compare" box: picks the flight for the comparison (compare.js), without opening it. */
  compareCell(id) {
    const box = document.createElement("input");
    box.type = "checkbox";
    box.className = "compare-pick";
    box.value = id;
    box.checked = this.compareIds.has(id);
    box.setAttribute("aria-label", `compare flight ${id}`);
    box.addEventListener("click", (e) => e.stopPropagation());
    box.addEventListener("change", () => {
      if (box.checked) this.compareIds.add(id); else this.compareIds.delete(id);
      this.onComparePick?.();
    });
    const cell = td("");
    cell.append(box);
    return cell;
  }

  async open(id) {
    this.selected = id;
    for (const tr of document.querySelectorAll("#flights-table tbody tr")) tr.classList.toggle("selected", tr.dataset.id === String(id));
    const f = await api.flight(id);
    $("flight-title").textContent = `Flight ${id}: ${f.status}`;
    this.calibrate.select(f);
    const meta = { source: f.source_detail ? `${f.source} ${f.source_detail}` : f.source, preset: f.preset,
      mission: f.mission_name, samples: f.sample_count, start: f.started_at, end: f.ended_at, duration: duration(f.duration_s) };
    $("flight-meta").replaceChildren(...Object.entries(meta).filter(([, v]) => v !== undefined && v !== null)
      .map(([k, v]) => { const s = document.createElement("span"); s.textContent = `${k}: ${v}`; return s; }));
    const events = f.events;
    $("flight-events").querySelector("tbody").replaceChildren(...events.map((ev) => {
      const tr = document.createElement("tr");
      const { message, ...rest } = ev.data ?? {};
      tr.append(td(Number.isFinite(ev.t_s) ? ev.t_s.toFixed(2) : ""), td(ev.kind),
        td(message ?? JSON.stringify(rest)), td(ev.operator ?? ""));
      return tr;
    }));
    const header = await csvHeader(id);
    this.renderColumns(header);
    await this.renderPlots(id, header, f.mission_id);
    this.custom.rebuild();
  }

  /** Called on animation frames: the track view draws when it changed. */
  render() {
    this.plan.render();
  }

  renderColumns(header) {
    const previous = new Set([...document.querySelectorAll("#csv-columns input:checked")].map((i) => i.value));
    $("csv-columns").replaceChildren(...header.map((c) => {
      const label = document.createElement("label");
      const box = document.createElement("input");
      box.type = "checkbox";
      box.value = c;
      box.checked = previous.size ? previous.has(c) : true;
      label.append(box, ` ${c}`);
      return label;
    }));
    this.updateLink();
  }

  checkAll(on) {
    for (const box of document.querySelectorAll("#csv-columns input")) box.checked = on;
    this.updateLink();
  }

  /** The download link of the chosen columns and time range; disabled, with the reason shown, when it would be wrong. */
  updateLink() {
    const boxes = [...document.querySelectorAll("#csv-columns input")];
    const chosen = boxes.filter((b) => b.checked).map((b) => b.value);
    const from = parseNum($("csv-from").value), to = parseNum($("csv-to").value);
    const reason = this.selected === null ? "choose a flight"
      : !chosen.length ? "choose at least one column"
        : from !== null && to !== null && from >= to ? "the time range is empty: from must be before to" : "";
    const link = $("csv-link");
    link.classList.toggle("disabled", Boolean(reason));
    link.setAttribute("aria-disabled", String(Boolean(reason)));
    $("csv-reason").textContent = reason;
    if (reason) { link.removeAttribute("href"); return; }
    const params = { columns: chosen.length < boxes.length ? chosen.join(",") : null, t_from: from, t_to: to };
    link.href = api.flightCsvUrl(this.selected, params);
    link.download = `flight-${this.selected}.csv`;
  }

  /** The flight's plots and its north-east track (with its mission's waylines, as in Fig 4-63). */
  async renderPlots(id, header, missionId) {
    for (const p of this.plots) p.destroy();
    this.plots = [];
    const wanted = [...PLOT_COLUMNS, "north_m", "east_m", "yaw_deg", "yaw_d_deg", "yaw_rate_d_dps"];
    const cols = [...new Set(wanted)].filter((c) => header.includes(c));
    const res = await fetch(api.flightCsvUrl(id, { columns: cols.join(",") }));
    const { columns } = parseCsv(await res.text());
    // as maskYawSetpoint() for live samples: no yaw setpoint is held while the yaw-rate loop runs
    if (columns.yaw_d_deg) columns.yaw_d_deg = columns.yaw_d_deg.map((v, i) => (Number.isFinite(columns.yaw_rate_d_dps?.[i]) ? null : v));
    const n = columns.t_s?.length ?? 0;
    const last = n ? Object.fromEntries(cols.map((c) => [c, columns[c][n - 1]])) : null;
    let mission = null;
    if (missionId) mission = fromServer(await api.mission(missionId).catch(() => ({ waypoints: [] })));
    this.track = { mission, sample: last, trail: { north: columns.north_m ?? [], east: columns.east_m ?? [] } };
    this.plan.fit();
    const container = $("flight-plots");
    container.replaceChildren();
    const width = Math.max(300, container.clientWidth - 4);
    for (const def of PLOT_DEFS) {
      const el = document.createElement("div");
      container.append(el);
      const plot = makePlot(def, el, width, 150, {}, `flight-${id}`);
      plot.setData([columns.t_s ?? [], ...def.series.map(([c]) => columns[c] ?? [])]);
      this.plots.push(plot);
    }
  }
}
