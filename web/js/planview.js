// The plan view: a local north-east grid in metres (north up), the airship with its heading and trail,
// the waylines and the active waypoint, the mission's geofence (inclusion and exclusion polygons and circles);
// in the mission editor waypoints are added, dragged and deleted here, and an editing tool (fence.js) may take
// the pointer first.
import { tileLayer } from "./tiles.js";

const HULL_LENGTH = 4.8;
const HULL_DIAMETER = 1.5;
const HIT_PX = 10;
const CLICK_SLOP_PX = 4;

/** A "nice" grid spacing (1, 2 or 5 times a power of ten) giving lines about `px` pixels apart. */
export function gridStep(pxPerMetre, px = 70) {
  const raw = px / pxPerMetre;
  const p = 10 ** Math.floor(Math.log10(raw));
  return [1, 2, 5, 10].map((k) => k * p).find((s) => s >= raw);
}

export class PlanView {
  /**
   * @param canvas   the canvas to draw on
   * @param source   (withTrail) => {mission, sample, trail: {north: [], east: []} (when asked), activeIndex, tiles}
   * @param editable true in the mission editor
   * @param onEdit   (kind, index, waypoints) after an add, move or delete
   */
  constructor(canvas, { source, editable = false, onEdit = () => {}, onSelect = () => {} }) {
    this.canvas = canvas;
    this.source = source;
    this.editable = editable;
    this.onEdit = onEdit;
    this.onSelect = onSelect;
    this.centre = [0, 0];     // [north, east] at the canvas centre, m
    this.scale = 8;           // pixels per metre
    this.follow = false;
    this.selected = -1;
    this.drag = null;
    this.tool = null;         // an editing tool ({active, pointerDown, pointerMove, pointerUp, contextMenu, keyDown}) served first
    this.dirty = true;
    canvas.addEventListener("pointerdown", (e) => this.pointerDown(e));
    canvas.addEventListener("pointermove", (e) => this.pointerMove(e));
    canvas.addEventListener("pointerup", () => this.pointerUp());
    canvas.addEventListener("wheel", (e) => this.wheel(e), { passive: false });
    canvas.addEventListener("contextmenu", (e) => this.contextMenu(e));
    canvas.tabIndex = 0;
    canvas.addEventListener("keydown", (e) => this.keyDown(e));
    this.size = { w: 0, h: 0 };   // CSS px, from the ResizeObserver (0 while hidden): no layout reads per frame
    this.drawnPose = null;
    new ResizeObserver(([entry]) => {
      this.size = { w: entry.contentRect.width, h: entry.contentRect.height };
      this.dirty = true;
    }).observe(canvas);
  }

  /** Screen position (CSS px) of a north-east point. */
  toScreen(n, e) {
    return [this.size.w / 2 + (e - this.centre[1]) * this.scale, this.size.h / 2 - (n - this.centre[0]) * this.scale];
  }

  /** North-east point (m) under a screen position. */
  toWorld(x, y) {
    return [this.centre[0] - (y - this.size.h / 2) / this.scale, this.centre[1] + (x - this.size.w / 2) / this.scale];
  }

  /** Zoom and pan so that the waypoints, the trail and the airship are all in view. */
  fit() {
    const { mission, sample, trail } = this.source(true);
    const pts = (mission?.waypoints ?? []).map((w) => [w[0], w[1]]);
    const fence = mission?.extras?.geofence;
    fence?.polygons?.forEach((p) => p.vertices.forEach((v) => pts.push(v)));
    fence?.circles?.forEach((c) => { pts.push([c.center[0] - c.radius_m, c.center[1] - c.radius_m], [c.center[0] + c.radius_m, c.center[1] + c.radius_m]); });
    trail?.north.forEach((n, i) => { if (n !== null) pts.push([n, trail.east[i]]); });
    if (sample && Number.isFinite(sample.north_m)) pts.push([sample.north_m, sample.east_m]);
    if (!pts.length) pts.push([0, 0]);
    const ns = pts.map((p) => p[0]), es = pts.map((p) => p[1]);
    const [n0, n1, e0, e1] = [Math.min(...ns), Math.max(...ns), Math.min(...es), Math.max(...es)];
    this.centre = [(n0 + n1) / 2, (e0 + e1) / 2];
    const spanPx = Math.min(this.size.w, this.size.h) * 0.8 || 400;
    this.scale = Math.min(40, Math.max(0.5, spanPx / Math.max(40, n1 - n0, e1 - e0)));   // at least a 40 m field
    this.dirty = true;
  }

  hitWaypoint(x, y) {
    const wps = this.source().mission?.waypoints ?? [];
    let best = -1, bestD = HIT_PX;
    wps.forEach((w, i) => {
      const [sx, sy] = this.toScreen(w[0], w[1]);
      const d = Math.hypot(sx - x, sy - y);
      if (d <= bestD) { best = i; bestD = d; }
    });
    return best;
  }

  /** Pointer position in the canvas' content box (inside its border), CSS px. */
  localXY(e) {
    const r = this.canvas.getBoundingClientRect();
    return [e.clientX - r.left - this.canvas.clientLeft, e.clientY - r.top - this.canvas.clientTop];
  }

  pointerDown(e) {
    if (e.button !== 0) return;
    const [x, y] = this.localXY(e);
    if (this.tool?.active && this.tool.pointerDown(x, y)) {
      this.drag = { kind: "tool", x0: x, y0: y, moved: false };
      this.canvas.setPointerCapture(e.pointerId);
      this.canvas.focus({ preventScroll: true });
      this.dirty = true;
      return;
    }
    const hit = this.editable ? this.hitWaypoint(x, y) : -1;
    this.drag = { kind: hit >= 0 ? "waypoint" : "pan", index: hit, x0: x, y0: y, centre0: [...this.centre], moved: false };
    if (hit >= 0) this.select(hit);
    this.canvas.setPointerCapture(e.pointerId);
    this.canvas.focus({ preventScroll: true });   // a scroll here would move the point under the pointer
  }

  pointerMove(e) {
    if (!this.drag) return;
    const [x, y] = this.localXY(e);
    if (Math.hypot(x - this.drag.x0, y - this.drag.y0) > CLICK_SLOP_PX) this.drag.moved = true;
    if (!this.drag.moved) return;
    if (this.drag.kind === "tool") {
      this.tool.pointerMove(x, y);
    } else if (this.drag.kind === "waypoint") {
      const wp = this.source().mission.waypoints[this.drag.index];
      const [n, east] = this.toWorld(x, y);
      wp[0] = round1(n); wp[1] = round1(east);
    } else {
      this.follow = false;
      this.centre = [this.drag.centre0[0] + (y - this.drag.y0) / this.scale,
        this.drag.centre0[1] - (x - this.drag.x0) / this.scale];
    }
    this.dirty = true;
  }

  pointerUp() {
    const drag = this.drag;
    this.drag = null;
    if (!drag) return;
    const mission = this.source().mission;
    if (drag.kind === "tool") {
      this.tool.pointerUp(drag.moved);
    } else if (drag.kind === "waypoint" && drag.moved) {
      this.onEdit("move", drag.index, mission.waypoints);
    } else if (drag.kind === "pan" && !drag.moved && this.editable && mission && !this.tool?.active) {
      const [n, east] = this.toWorld(drag.x0, drag.y0);   // where the click started
      const wps = mission.waypoints;
      const down = wps.length ? wps[wps.length - 1][2] : -4;
      wps.push([round1(n), round1(east), down]);
      this.select(wps.length - 1);
      this.onEdit("add", wps.length - 1, wps);
    }
    this.dirty = true;
  }

  contextMenu(e) {
    if (!this.editable) return;
    e.preventDefault();
    const [x, y] = this.localXY(e);
    if (this.tool?.active) { this.tool.contextMenu(x, y); this.dirty = true; return; }
    const hit = this.hitWaypoint(x, y);
    if (hit >= 0) this.deleteWaypoint(hit);
  }

  keyDown(e) {
    if (this.tool?.active) { if (this.tool.keyDown(e)) this.dirty = true; return; }
    if (this.editable && (e.key === "Delete" || e.key === "Backspace") && this.selected >= 0) {
      e.preventDefault();
      this.deleteWaypoint(this.selected);
    }
  }

  deleteWaypoint(index) {
    const wps = this.source().mission.waypoints;
    wps.splice(index, 1);
    this.select(-1);
    this.onEdit("delete", index, wps);
    this.dirty = true;
  }

  select(index) {
    this.selected = index;
    this.onSelect(index);
    this.dirty = true;
  }

  wheel(e) {
    e.preventDefault();
    const [x, y] = this.localXY(e);
    const before = this.toWorld(x, y);
    this.scale = Math.min(200, Math.max(0.2, this.scale * Math.exp(-e.deltaY * 0.0015)));
    const after = this.toWorld(x, y);
    this.centre = [this.centre[0] + before[0] - after[0], this.centre[1] + before[1] - after[1]];
    this.dirty = true;
  }

  /** Has the airship moved by half a pixel or turned by half a degree since the last drawing? */
  poseChanged(sample) {
    const p = this.drawnPose;
    if (!sample || !p) return sample !== p;
    return Math.hypot(sample.north_m - p.north_m, sample.east_m - p.east_m) * this.scale >= 0.5
      || Math.abs(sample.yaw_deg - p.yaw_deg) >= 0.5 || Math.abs((sample.yaw_d_deg ?? 0) - (p.yaw_d_deg ?? 0)) >= 0.5
      || sample.wp_index !== p.wp_index;
  }

  /** Draw when something changed: an edit, a resize, or new telemetry (`fresh`) that moves a pixel. */
  render(fresh = false) {
    if (this.size.w <= 0) return;
    const { sample } = this.source(false);
    if (!this.dirty && !(fresh && this.poseChanged(sample))) return;
    this.dirty = false;
    this.drawnPose = sample;
    const { mission, trail, activeIndex, tiles } = this.source(true);
    if (this.follow && sample && Number.isFinite(sample.north_m)) this.centre = [sample.north_m, sample.east_m];
    const c = this.canvas, dpr = window.devicePixelRatio || 1;
    const { w, h } = this.size;
    if (c.width !== Math.round(w * dpr) || c.height !== Math.round(h * dpr)) {
      c.width = Math.round(w * dpr); c.height = Math.round(h * dpr);
    }
    const g = c.getContext("2d");
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.clearRect(0, 0, w, h);
    const onTiles = Boolean(tiles?.url);
    if (onTiles) tileLayer.draw(g, this, tiles, () => { this.dirty = true; });
    this.drawGrid(g, w, h, onTiles);
    if (mission?.extras?.geofence) this.drawFence(g, mission.extras.geofence, this.tool?.active ? this.tool.selection : null);
    if (mission?.waypoints?.length) this.drawMission(g, mission, activeIndex);
    if (trail) this.drawTrail(g, trail);
    if (sample && Number.isFinite(sample.north_m)) this.drawAirship(g, sample);
  }

  drawGrid(g, w, h, onTiles) {
    const step = gridStep(this.scale);
    const label = (text, x, y) => {   // over map tiles, labels get a white halo
      if (onTiles) { g.strokeStyle = "#fff"; g.lineWidth = 3; g.strokeText(text, x, y); g.lineWidth = 1; }
      g.fillText(text, x, y);
    };
    const [nTop, eLeft] = this.toWorld(0, 0);
    const [nBottom, eRight] = this.toWorld(w, h);
    g.lineWidth = 1;
    g.font = "11px system-ui";
    g.fillStyle = "#5d6d7e";
    for (let e = Math.ceil(eLeft / step) * step; e <= eRight; e += step) {
      const [x] = this.toScreen(0, e);
      g.strokeStyle = Math.abs(e) < 1e-9 ? "#8795a1" : "#e1e6eb";
      g.beginPath(); g.moveTo(x, 0); g.lineTo(x, h); g.stroke();
      g.textAlign = "center"; label(`${+e.toFixed(3)}`, x, h - 4);
    }
    for (let n = Math.ceil(nBottom / step) * step; n <= nTop; n += step) {
      const [, y] = this.toScreen(n, 0);
      g.strokeStyle = Math.abs(n) < 1e-9 ? "#8795a1" : "#e1e6eb";
      g.beginPath(); g.moveTo(0, y); g.lineTo(w, y); g.stroke();
      g.textAlign = "left"; label(`${+n.toFixed(3)}`, 3, y - 3);
    }
    g.fillStyle = "#17202a"; g.textAlign = "right"; g.font = "600 12px system-ui";
    label(`N \u2191   grid ${step} m   E \u2192`, w - 8, 16);
  }

  drawMission(g, mission, activeIndex) {
    const wps = mission.waypoints;
    const pts = wps.map((p) => this.toScreen(p[0], p[1]));
    g.lineWidth = 2; g.strokeStyle = "#1f6feb"; g.setLineDash([8, 5]);
    g.beginPath(); pts.forEach(([x, y], i) => (i ? g.lineTo(x, y) : g.moveTo(x, y))); g.stroke();
    g.setLineDash([]);
    if (activeIndex > 0 && activeIndex < pts.length) {
      g.lineWidth = 4; g.strokeStyle = "#1a7f37";
      g.beginPath(); g.moveTo(...pts[activeIndex - 1]); g.lineTo(...pts[activeIndex]); g.stroke();
      const radius = (mission.switch_radius_m ?? 4) * this.scale;
      g.lineWidth = 1; g.setLineDash([3, 3]);
      g.beginPath(); g.arc(...pts[activeIndex], radius, 0, 2 * Math.PI); g.stroke(); g.setLineDash([]);
    }
    pts.forEach(([x, y], i) => {
      const active = i === activeIndex;
      g.fillStyle = active ? "#1a7f37" : "#fff";
      g.strokeStyle = i === this.selected ? "#b58100" : active ? "#1a7f37" : "#1f6feb";
      g.lineWidth = i === this.selected ? 4 : 2;
      g.beginPath(); g.arc(x, y, 7, 0, 2 * Math.PI); g.fill(); g.stroke();
      g.fillStyle = "#17202a"; g.font = "600 12px system-ui"; g.textAlign = "left";
      g.fillText(`${i}`, x + 9, y - 8);
    });
  }

  /** The geofence: inclusion shapes green, exclusion shapes red and hatched by a tint; with `selection` (the
   * fence tool's {kind: "polygon" | "circle", index}) every vertex, centre and radius handle, the selected shape bold. */
  drawFence(g, fence, selection) {
    const style = (inclusion, selected) => {
      g.strokeStyle = inclusion ? "#1a7f37" : "#c62828";
      g.fillStyle = inclusion ? "#1a7f3712" : "#c6282826";
      g.lineWidth = selected ? 3.5 : 2;
      g.setLineDash(inclusion ? [] : [6, 4]);
    };
    const handle = (x, y) => { g.setLineDash([]); g.lineWidth = 1.5; g.fillStyle = "#fff"; g.fillRect(x - 4, y - 4, 8, 8); g.strokeRect(x - 4, y - 4, 8, 8); };
    (fence.polygons ?? []).forEach((p, i) => {
      const pts = p.vertices.map((v) => this.toScreen(v[0], v[1]));
      const selected = selection?.kind === "polygon" && selection.index === i;
      style(p.inclusion, selected);
      g.beginPath(); pts.forEach(([x, y], k) => (k ? g.lineTo(x, y) : g.moveTo(x, y))); g.closePath(); g.fill(); g.stroke();
      if (selection) pts.forEach(([x, y]) => handle(x, y));
    });
    (fence.circles ?? []).forEach((c, i) => {
      const [x, y] = this.toScreen(c.center[0], c.center[1]);
      const selected = selection?.kind === "circle" && selection.index === i;
      style(c.inclusion, selected);
      g.beginPath(); g.arc(x, y, c.radius_m * this.scale, 0, 2 * Math.PI); g.fill(); g.stroke();
      if (selection) { handle(x, y); handle(x + c.radius_m * this.scale, y); }
    });
    g.setLineDash([]);
  }

  drawTrail(g, trail) {
    const { north, east } = trail;
    if (north.length < 2) return;
    g.lineWidth = 1.5; g.strokeStyle = "#c62828aa";
    g.beginPath();
    let started = false;
    for (let i = 0; i < north.length; i++) {
      if (north[i] === null) { started = false; continue; }
      const [x, y] = this.toScreen(north[i], east[i]);
      if (started) g.lineTo(x, y); else { g.moveTo(x, y); started = true; }
    }
    g.stroke();
  }

  drawAirship(g, s) {
    const [x, y] = this.toScreen(s.north_m, s.east_m);
    const yaw = ((s.yaw_deg ?? 0) * Math.PI) / 180;   // 0 = north, clockwise positive
    const len = Math.max(HULL_LENGTH * this.scale, 18), dia = Math.max(HULL_DIAMETER * this.scale, 7);
    g.save();
    g.translate(x, y);
    g.rotate(yaw);
    g.fillStyle = "#c62828"; g.strokeStyle = "#7f1616"; g.lineWidth = 1.5;
    g.beginPath(); g.ellipse(0, 0, dia / 2, len / 2, 0, 0, 2 * Math.PI); g.fill(); g.stroke();
    g.strokeStyle = "#7f1616"; g.lineWidth = 2;
    g.beginPath(); g.moveTo(0, -len / 2); g.lineTo(0, -len / 2 - 22); g.stroke();
    g.restore();
    if (Number.isFinite(s.yaw_d_deg)) {
      const yd = (s.yaw_d_deg * Math.PI) / 180, r = len / 2 + 30;
      g.strokeStyle = "#1f6feb"; g.lineWidth = 1.5; g.setLineDash([4, 3]);
      g.beginPath(); g.moveTo(x, y); g.lineTo(x + r * Math.sin(yd), y - r * Math.cos(yd)); g.stroke();
      g.setLineDash([]);
    }
  }
}

function round1(v) {
  return Math.round(v * 10) / 10;
}
