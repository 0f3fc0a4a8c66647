// Any field, any plot: plots the user adds, of any flight-log columns. A time plot draws several columns on
// the shared time axis (its cursor synced with the other plots); an x-y plot draws one column against another
// (north against east, thrust against speed). The layout is kept per browser (localStorage), one per view.
import { makePlot } from "./plots.js";

/** The flight-log's numeric columns (telemetry/columns.py NUMERIC_COLUMNS; a test keeps them equal). */
export const NUMERIC_COLUMNS = ["t_s", "north_m", "east_m", "down_m", "height_m", "u_mps", "v_mps", "w_mps",
  "vn_mps", "ve_mps", "vd_mps", "roll_deg", "pitch_deg", "yaw_deg", "p_dps", "q_dps", "r_dps",
  "roll_d_deg", "pitch_d_deg", "yaw_d_deg", "u_d_mps", "height_d_m", "yaw_rate_d_dps",
  "thrust1_n", "thrust2_n", "thrust3_n", "thrust4_n", "thrust1_cmd_n", "thrust2_cmd_n", "thrust3_cmd_n", "thrust4_cmd_n",
  "servo1_deg", "servo2_deg", "servo3_deg", "servo4_deg", "servo1_cmd_deg", "servo2_cmd_deg", "servo3_cmd_deg", "servo4_cmd_deg",
  "fx_thrust_n", "fz_thrust_n", "mx_thrust_nm", "my_thrust_nm", "mz_thrust_nm", "wind_n_mps", "wind_e_mps", "wind_d_mps",
  "airspeed_mps", "xtrack_m", "vtrack_m", "wp_index", "battery_cpu_v", "battery_motor_v", "gps_sats"];

export const PALETTE = ["#c62828", "#1f6feb", "#1a7f37", "#b58100", "#7b1fa2", "#00838f", "#5d6d7e", "#d81b60"];
const STORE_PREFIX = "airship-gs.custom-plots.";
const REDRAW_MS = 200;

/** The layout kept for `scope`: [{kind: "time" | "xy", columns: [...]}]; [] when none or unreadable. */
export function loadLayout(scope) {
  try {
    const layout = JSON.parse(localStorage.getItem(STORE_PREFIX + scope) ?? "[]");
    return Array.isArray(layout) ? layout.filter((p) => p && Array.isArray(p.columns)
      && p.columns.every((c) => NUMERIC_COLUMNS.includes(c)) && (p.kind === "time" || p.kind === "xy")) : [];
  } catch {
    return [];
  }
}

export function saveLayout(scope, layout) {
  localStorage.setItem(STORE_PREFIX + scope, JSON.stringify(layout));
}

/** Why the choice cannot be plotted, or "" when it can. */
export function choiceProblem(kind, columns) {
  if (kind === "xy") return columns.length === 2 ? "" : "an x-y plot takes two columns: x first, then y";
  return columns.length ? "" : "choose one or more columns";
}

/** A y or x range around [min, max], padded, never empty. */
function padded(min, max) {
  if (!Number.isFinite(min) || !Number.isFinite(max)) return [-1, 1];
  const pad = Math.max(0.5 * Math.max(0, 1e-6 - (max - min)) + 0.05 * (max - min), 1e-3);
  return [min - pad, max + pad];
}

function niceTicks([lo, hi], count = 5) {
  const raw = (hi - lo) / count;
  const mag = 10 ** Math.floor(Math.log10(raw));
  const step = [1, 2, 5, 10].map((m) => m * mag).find((s) => s >= raw) ?? raw;
  const ticks = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + 1e-12; v += step) ticks.push(Number(v.toFixed(10)));
  return ticks;
}

/** One column against another on a canvas: the trace in time order, its newest point marked. */
export class XYPlot {
  constructor(el, xName, yName, width, height = 220) {
    this.xName = xName;
    this.yName = yName;
    this.canvas = document.createElement("canvas");
    this.canvas.className = "xy-plot";
    this.canvas.setAttribute("aria-label", `${yName} against ${xName}`);
    el.append(this.canvas);
    this.setSize(width, height);
    this.x = [];
    this.y = [];
  }

  setSize(width, height = this.height) {
    this.width = Math.min(width, 520);
    this.height = height;
    const dpr = window.devicePixelRatio || 1;
    this.canvas.style.width = `${this.width}px`;
    this.canvas.style.height = `${height}px`;
    this.canvas.width = Math.round(this.width * dpr);
    this.canvas.height = Math.round(height * dpr);
  }

  setData(x, y) {
    this.x = x;
    this.y = y;
    this.draw();
  }

  draw() {
    const g = this.canvas.getContext("2d"), dpr = window.devicePixelRatio || 1;
    const w = this.width, h = this.height, left = 52, bottom = 34, top = 8, right = 10;
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.clearRect(0, 0, w, h);
    const pts = [];
    for (let i = 0; i < this.x.length; i++) {
      if (Number.isFinite(this.x[i]) && Number.isFinite(this.y[i])) pts.push([this.x[i], this.y[i]]);
    }
    const xr = padded(Math.min(...pts.map((p) => p[0])), Math.max(...pts.map((p) => p[0])));
    const yr = padded(Math.min(...pts.map((p) => p[1])), Math.max(...pts.map((p) => p[1])));
    const px = (v) => left + ((v - xr[0]) / (xr[1] - xr[0])) * (w - left - right);
    const py = (v) => h - bottom - ((v - yr[0]) / (yr[1] - yr[0])) * (h - bottom - top);
    g.font = "11px system-ui"; g.fillStyle = "#5d6d7e"; g.strokeStyle = "#e1e6eb"; g.lineWidth = 1;
    g.textAlign = "center";
    for (const v of niceTicks(xr)) {
      g.beginPath(); g.moveTo(px(v), top); g.lineTo(px(v), h - bottom); g.stroke();
      g.fillText(String(v), px(v), h - bottom + 13);
    }
    g.textAlign = "right";
    for (const v of niceTicks(yr)) {
      g.beginPath(); g.moveTo(left, py(v)); g.lineTo(w - right, py(v)); g.stroke();
      g.fillText(String(v), left - 4, py(v) + 4);
    }
    g.fillStyle = "#17202a"; g.textAlign = "center";
    g.fillText(this.xName, left + (w - left - right) / 2, h - 4);
    g.save(); g.translate(11, top + (h - bottom - top) / 2); g.rotate(-Math.PI / 2); g.fillText(this.yName, 0, 0); g.restore();
    if (!pts.length) return;
    g.strokeStyle = PALETTE[1]; g.lineWidth = 1.5;
    g.beginPath();
    pts.forEach(([x, y], i) => (i ? g.lineTo(px(x), py(y)) : g.moveTo(px(x), py(y))));
    g.stroke();
    const [lx, ly] = pts[pts.length - 1];
    g.fillStyle = PALETTE[0];
    g.beginPath(); g.arc(px(lx), py(ly), 4, 0, 2 * Math.PI); g.fill();
  }

  destroy() { this.canvas.parentElement?.remove(); }
}

/**
 * The plots the user added to one view, with the controls that add them.
 * @param root     the element the controls and plots go in
 * @param scope    the layout's name in localStorage ("fly", "flights")
 * @param syncKey  () => the uPlot cursor-sync key of the view's other plots
 * @param load     async (columns) => {t_s: [...], column: [...]}: the data of a plot
 */
export class CustomPlots {
  constructor(root, { scope, syncKey, load }) {
    this.root = root;
    this.scope = scope;
    this.syncKey = syncKey;
    this.load = load;
    this.layout = loadLayout(scope);
    this.plots = [];
    this.drawnAt = -Infinity;
    this.drawnVersion = -1;
    this.buildControls();
    this.list = document.createElement("div");
    this.list.className = "cp-list";
    root.append(this.list);
    this.rebuild();
  }

  buildControls() {
    const bar = document.createElement("div");
    bar.className = "plot-bar cp-bar";
    this.kind = document.createElement("select");
    this.kind.className = "cp-kind";
    this.kind.setAttribute("aria-label", "kind of plot");
    for (const [v, t] of [["time", "time plot"], ["xy", "x-y plot (x first)"]]) this.kind.append(new Option(t, v));
    this.columns = document.createElement("select");
    this.columns.className = "cp-columns";
    this.columns.multiple = true;
    this.columns.size = 4;
    this.columns.setAttribute("aria-label", "columns to plot");
    for (const c of NUMERIC_COLUMNS.filter((c) => c !== "t_s")) this.columns.append(new Option(c, c));
    this.addButton = document.createElement("button");
    this.addButton.className = "cp-add";
    this.addButton.textContent = "Add plot";
    this.reason = document.createElement("span");
    this.reason.className = "cp-reason muted small";
    this.picked = [];
    const update = () => {
      const selected = [...this.columns.selectedOptions].map((o) => o.value);
      this.picked = [...this.picked.filter((c) => selected.includes(c)), ...selected.filter((c) => !this.picked.includes(c))];
      const problem = choiceProblem(this.kind.value, this.picked);
      this.addButton.disabled = Boolean(problem);
      this.reason.textContent = problem || (this.kind.value === "xy" ? `x: ${this.picked[0]}, y: ${this.picked[1]}`
        : this.picked.join(", "));
    };
    this.kind.addEventListener("change", update);
    this.columns.addEventListener("change", update);
    this.addButton.addEventListener("click", () => {
      this.add({ kind: this.kind.value, columns: this.chosen() });
      for (const o of this.columns.options) o.selected = false;
      update();
    });
    bar.append(this.kind, this.columns, this.addButton, this.reason);
    this.root.append(bar);
    update();
  }

  /** The columns chosen, in the order they were picked (an x-y plot's x first). */
  chosen() {
    return [...this.picked];
  }

  add(def) {
    this.layout.push(def);
    saveLayout(this.scope, this.layout);
    this.rebuild();
  }

  remove(index) {
    this.layout.splice(index, 1);
    saveLayout(this.scope, this.layout);
    this.rebuild();
  }

  /** Make the plots of the layout again (a new flight, a new sync key, a change of layout). */
  rebuild() {
    for (const p of this.plots) p.plot.destroy();
    this.plots = [];
    this.list.replaceChildren();
    const width = Math.max(300, this.root.clientWidth - 4);
    this.layout.forEach((def, index) => {
      const box = document.createElement("div");
      box.className = "cp-plot";
      box.dataset.kind = def.kind;
      box.dataset.columns = def.columns.join(",");
      const head = document.createElement("div");
      head.className = "cp-head";
      const title = document.createElement("span");
      title.textContent = def.kind === "xy" ? `${def.columns[1]} against ${def.columns[0]}` : def.columns.join(", ");
      const remove = document.createElement("button");
      remove.textContent = "Remove";
      remove.className = "cp-remove";
      remove.addEventListener("click", () => this.remove(index));
      head.append(title, remove);
      const el = document.createElement("div");
      box.append(head, el);
      this.list.append(box);
      const plot = def.kind === "xy" ? new XYPlot(el, def.columns[0], def.columns[1], width)
        : makePlot({ title: "", minSpan: 0.1, series: def.columns.map((c, i) => [c, c, PALETTE[i % PALETTE.length]]) },
          el, width, 150, {}, this.syncKey());
      this.plots.push({ def, plot, box });
    });
    this.drawnVersion = -1;
    this.refresh();
  }

  /** Read every plot's data and draw it. */
  async refresh() {
    for (const p of this.plots) {
      const data = await this.load(p.def.columns);
      if (!this.plots.includes(p)) return;   // rebuilt meanwhile
      if (p.def.kind === "xy") p.plot.setData(data[p.def.columns[0]] ?? [], data[p.def.columns[1]] ?? []);
      else p.plot.setData([data.t_s ?? [], ...p.def.columns.map((c) => data[c] ?? [])]);
      p.box.dataset.points = String(data.t_s?.length ?? 0);
    }
  }

  /** On animation frames, for views fed live: redraw when `version` changed, at most every REDRAW_MS. */
  render(now, version) {
    if (!this.plots.length || version === this.drawnVersion || now - this.drawnAt < REDRAW_MS) return;
    if (this.root.offsetParent === null) return;   // hidden
    this.drawnVersion = version;
    this.drawnAt = now;
    this.refresh();
  }
}
