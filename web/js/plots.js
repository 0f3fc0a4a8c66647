// Live uPlot plots of the running flight, redrawn on animation frames (never per message).
import uPlot from "../vendor/uPlot.esm.js";

const DASH = [6, 4];
const PLOTS_PER_FRAME = 2;
const C = { red: "#c62828", blue: "#1f6feb", green: "#1a7f37", amber: "#b58100", violet: "#7b1fa2", grey: "#5d6d7e" };

/** What is plotted: one entry per plot, several signals each (flight-log field names). */
export const PLOT_DEFS = [
  { title: "Roll and pitch, deg", minSpan: 2, series: [
    ["roll_deg", "roll", C.red], ["roll_d_deg", "roll_d", C.red, DASH],
    ["pitch_deg", "pitch", C.blue], ["pitch_d_deg", "pitch_d", C.blue, DASH]] },
  { title: "Yaw, deg", minSpan: 10, series: [["yaw_deg", "yaw", C.violet], ["yaw_d_deg", "yaw_d", C.violet, DASH]] },
  { title: "Height, m", minSpan: 1, series: [["height_m", "h", C.green], ["height_d_m", "h_d", C.green, DASH]] },
  { title: "Speed, m/s", minSpan: 0.5, series: [
    ["u_mps", "u", C.blue], ["u_d_mps", "u_d", C.blue, DASH], ["airspeed_mps", "airspeed", C.grey]] },
  { title: "Thrust, N", minSpan: 1, series: [
    ["thrust1_n", "T1", C.red], ["thrust2_n", "T2", C.amber], ["thrust3_n", "T3", C.green], ["thrust4_n", "T4", C.blue]] },
  { title: "Cross-track error, m", minSpan: 1, series: [["xtrack_m", "y_t", C.red], ["vtrack_m", "z_t", C.blue]] },
];

/** A y range around the data, at least `minSpan` wide (a flat trace sits mid-plot, not on a 0-100 axis). */
export function paddedRange(minSpan) {
  return (u, min, max) => {
    if (min === null || max === null) return [-minSpan / 2, minSpan / 2];
    const pad = Math.max(0, minSpan - (max - min)) / 2 + 0.05 * (max - min);
    return [min - pad, max + pad];
  };
}

/** Every column the plots need, t_s first. */
export const PLOT_COLUMNS = ["t_s", ...new Set(PLOT_DEFS.flatMap((d) => d.series.map((s) => s[0])))];

/** One uPlot for `def` in `el`; `hooks` are passed through (zoom handling of the live plots). */
export function makePlot(def, el, width, height = 130, hooks = {}, syncKey = "airship") {
  const opts = {
    title: def.title,
    width,
    height,
    scales: { x: { time: false }, y: { range: paddedRange(def.minSpan) } },
    axes: [{ size: 30 }, { size: 46 }],
    legend: { live: true },
    cursor: { sync: { key: syncKey }, drag: { x: true, y: false } },
    series: [{ label: "t, s", value: (u, v) => (v == null ? "-" : v.toFixed(2)) },
      ...def.series.map(([, label, stroke, dash]) => ({
        label, stroke, width: 1.5, dash, points: { show: false },
        value: (u, v) => (v == null ? "-" : v.toFixed(2)),
      }))],
    hooks,
  };
  return new uPlot(opts, [[], ...def.series.map(() => [])], el);
}

/** The live plots: a window of recent samples drawn at most once per animation frame, with pause and zoom. */
export class LivePlots {
  constructor(container, sampleWindow, { pauseButton, windowSelect }) {
    this.container = container;
    this.window = sampleWindow;
    this.seconds = Number(windowSelect.value);
    this.paused = false;
    this.redraws = 0;   // plot redraws so far (tests and the benchmark read it)
    this.pauseButton = pauseButton;
    const width = Math.max(300, container.clientWidth - 4);
    const zoomHooks = { setSelect: [(u) => { if (u.select.width > 2) this.zoomAll(u); }] };
    this.plots = PLOT_DEFS.map((def) => {
      const el = document.createElement("div");
      container.append(el);
      const plot = makePlot(def, el, width, 130, zoomHooks);
      plot.over.addEventListener("dblclick", () => this.setPaused(false));   // back to the live window
      return { def, plot, version: -1, drawnAt: -Infinity };
    });
    this.width = width;
    pauseButton.addEventListener("click", () => this.setPaused(!this.paused));
    windowSelect.addEventListener("change", () => { this.seconds = Number(windowSelect.value); this.redrawAll(); });
    new ResizeObserver(([entry]) => { this.width = entry.contentRect.width; this.resize(); }).observe(container);
  }

  /**
   * Shortest time between redraws, ms: the time the trace takes to scroll by one pixel. The x axis
   * always spans the whole window (a strip chart), so a 60 s window 520 px wide scrolls 8.7 px/s and
   * redraws about 9 times a second, while a 10 s window redraws on about every frame.
   */
  redrawPeriodMs() {
    const plotArea = this.plots[0].plot.bbox.width / (window.devicePixelRatio || 1);   // inside the axes
    return this.width > 0 && plotArea > 0 ? (1000 * this.seconds) / plotArea : Infinity;
  }

  /** Zoom every plot to the time range selected on `source`, and pause so the view holds still. */
  zoomAll(source) {
    const min = source.posToVal(source.select.left, "x");
    const max = source.posToVal(source.select.left + source.select.width, "x");
    this.setPaused(true);
    for (const { plot } of this.plots) {
      plot.setScale("x", { min, max });
      plot.setSelect({ left: 0, top: 0, width: 0, height: 0 }, false);
    }
  }

  setPaused(paused) {
    this.paused = paused;
    this.pauseButton.textContent = paused ? "Resume" : "Pause";
    this.pauseButton.classList.toggle("paused-note", paused);
    if (!paused) this.redrawAll();
  }

  redrawAll() {
    for (const p of this.plots) p.version = -1;
  }

  resize() {
    if (this.width <= 0) return;   // hidden
    const width = Math.max(300, this.width - 4);
    for (const { plot } of this.plots) if (Math.abs(plot.width - width) > 1) plot.setSize({ width, height: plot.height });
  }

  /**
   * Called on each animation frame: redraw the plots that have new samples, are visible and whose trace
   * would move by a pixel or more; at most PLOTS_PER_FRAME of them, the longest-waiting first, so the
   * drawing is spread over frames instead of landing in one.
   */
  render(now) {
    if (this.paused || this.width <= 0) return;
    const version = this.window.version;
    const period = this.redrawPeriodMs();
    const due = this.plots.filter((p) => p.version !== version && (p.version === -1 || now - p.drawnAt >= period));
    if (!due.length) return;
    due.sort((a, b) => a.drawnAt - b.drawnAt);
    const batch = due.slice(0, PLOTS_PER_FRAME);
    const columns = ["t_s", ...new Set(batch.flatMap((p) => p.def.series.map((s) => s[0])))];
    const [t, ...cols] = this.window.tail(columns, this.seconds);
    const byName = Object.fromEntries(columns.slice(1).map((c, i) => [c, cols[i]]));
    const newest = t.length ? t[t.length - 1] : 0;
    const min = Math.max(0, newest - this.seconds);
    const range = { min, max: min + this.seconds };   // from t = 0 the trace fills the window, then scrolls
    for (const p of batch) {
      p.plot.setData([t, ...p.def.series.map((s) => byName[s[0]])], false);
      p.plot.setScale("x", range);   // y re-ranges to the data in view
      p.version = version;
      p.drawnAt = now;
    }
    this.redraws += batch.length;
  }
}
