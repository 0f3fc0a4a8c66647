// The geofence editor of the mission tab: inclusion and exclusion polygons and circles (NED metres, as
// telemetry.geofence.Geofence stores them in the mission's extras), edited on the mission's plan view
// (planview.js draws them) and saved with the mission by its PUT. With "Edit fence" on, the plan view's
// pointer goes here: drag a vertex, a circle's centre or its radius handle; click beside a selected
// polygon to add a vertex on its nearest edge; right-click a vertex (or a centre) to delete it (a polygon
// keeps at least 3: deleting one more deletes the polygon); Delete removes the selected shape.
// The live plan view shows the fence of the mission being flown, fetched from its stored mission.
import { api } from "./api.js";
import { emit, on, state } from "./bus.js";
import { parseNum } from "./format.js";

const HIT_PX = 9;
const NEW_HALF_M = 10;   // a new polygon is a 20 m square, a new circle 10 m in radius, at the view's centre
const MIN_RADIUS_M = 0.5;

const round1 = (v) => Math.round(v * 10) / 10;

function insidePolygon(vertices, n, e) {
  let inside = false;
  for (let i = 0, j = vertices.length - 1; i < vertices.length; j = i++) {
    const [ni, ei] = vertices[i], [nj, ej] = vertices[j];
    if ((ei > e) !== (ej > e) && n < ni + ((e - ei) * (nj - ni)) / (ej - ei)) inside = !inside;
  }
  return inside;
}

/** Distance (px) from point p to segment a-b, all [x, y]. */
function segmentDistance(p, a, b) {
  const [dx, dy] = [b[0] - a[0], b[1] - a[1]];
  const t = Math.max(0, Math.min(1, ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy || 1)));
  return Math.hypot(p[0] - a[0] - t * dx, p[1] - a[1] - t * dy);
}

function button(text, title, onClick) {
  const b = document.createElement("button");
  b.textContent = text;
  b.title = title;
  b.addEventListener("click", onClick);
  return b;
}

export class FenceEditor {
  /** @param plan the mission editor's PlanView; @param onChange called after every edit of the fence */
  constructor(plan, onChange) {
    this.plan = plan;
    this.onChange = onChange;
    this.active = false;
    this.selection = null;   // {kind: "polygon" | "circle", index}
    this.drag = null;        // {what: "vertex" | "center" | "radius", index, vertex}
    plan.tool = this;
    this.buildBar(plan.canvas);
    this.edited = state.mission;
    on("mission", () => {
      if (state.mission !== this.edited) { this.edited = state.mission; this.selection = null; }   // another mission loaded
      this.renderBar();
    });
    followFlownFence();
  }

  get fence() {
    return state.mission.extras?.geofence ?? null;
  }

  buildBar(canvas) {
    const bar = document.createElement("div");
    bar.id = "fence-bar";
    bar.className = "row small";
    const label = document.createElement("label");
    this.toggle = document.createElement("input");
    this.toggle.type = "checkbox";
    this.toggle.id = "fence-edit";
    this.toggle.addEventListener("change", () => this.setActive(this.toggle.checked));
    label.append(this.toggle, " Edit fence");
    this.radius = document.createElement("input");
    Object.assign(this.radius, { id: "fence-radius", type: "number", step: "0.5", min: String(MIN_RADIUS_M), className: "num" });
    this.radius.addEventListener("change", () => this.setRadius());
    const radiusLabel = document.createElement("label");
    radiusLabel.append("radius ", this.radius, " m");
    this.remove = button("Delete shape", "delete the selected fence shape (or select it and press Delete)", () => this.deleteShape());
    this.remove.id = "btn-fence-delete";
    this.status = document.createElement("span");
    this.status.id = "fence-status";
    this.status.className = "muted";
    const adders = [["polygon", true], ["polygon", false], ["circle", true], ["circle", false]].map(([kind, inclusion]) => {
      const b = button(`+ ${inclusion ? "inclusion" : "exclusion"} ${kind}`,
        `${inclusion ? "fly only inside it" : "never enter it"}: added at the view's centre`, () => this.addShape(kind, inclusion));
      b.id = `btn-fence-${kind}-${inclusion ? "in" : "out"}`;
      return b;
    });
    this.adders = adders;
    bar.append(label, ...adders, radiusLabel, this.remove, this.status);
    canvas.after(bar);
    this.renderBar();
  }

  renderBar() {
    const fence = this.fence;
    const n = (fence?.polygons?.length ?? 0) + (fence?.circles?.length ?? 0);
    this.status.textContent = n ? `fence: ${fence.polygons?.length ?? 0} polygons, ${fence.circles?.length ?? 0} circles` : "no fence";
    for (const b of this.adders) b.disabled = !this.active;
    const shape = this.selectedShape();
    this.remove.disabled = !this.active || !shape;
    this.radius.disabled = !this.active || this.selection?.kind !== "circle";
    if (this.selection?.kind === "circle" && shape && document.activeElement !== this.radius) this.radius.value = shape.radius_m;
  }

  setActive(active) {
    this.active = active;
    this.selection = active ? this.selection : null;
    this.plan.canvas.classList.toggle("fence-editing", active);
    this.plan.dirty = true;
    this.renderBar();
  }

  selectedShape() {
    const s = this.selection, fence = this.fence;
    if (!s || !fence) return null;
    return (s.kind === "polygon" ? fence.polygons : fence.circles)?.[s.index] ?? null;
  }

  ensureFence() {
    state.mission.extras ??= {};
    state.mission.extras.geofence ??= { polygons: [], circles: [] };
    state.mission.extras.geofence.polygons ??= [];
    state.mission.extras.geofence.circles ??= [];
    return state.mission.extras.geofence;
  }

  changed() {
    const fence = this.fence;
    if (fence && !fence.polygons?.length && !fence.circles?.length) delete state.mission.extras.geofence;
    this.plan.dirty = true;
    this.renderBar();
    this.onChange();
  }

  addShape(kind, inclusion) {
    const fence = this.ensureFence();
    const [n, e] = this.plan.centre.map(round1);
    if (kind === "polygon") {
      const h = NEW_HALF_M;
      fence.polygons.push({ inclusion, vertices: [[n - h, e - h], [n + h, e - h], [n + h, e + h], [n - h, e + h]] });
      this.selection = { kind, index: fence.polygons.length - 1 };
    } else {
      fence.circles.push({ inclusion, center: [n, e], radius_m: NEW_HALF_M });
      this.selection = { kind, index: fence.circles.length - 1 };
    }
    this.changed();
  }

  deleteShape() {
    const s = this.selection, fence = this.fence;
    if (!s || !fence) return;
    (s.kind === "polygon" ? fence.polygons : fence.circles).splice(s.index, 1);
    this.selection = null;
    this.changed();
  }

  setRadius() {
    const shape = this.selection?.kind === "circle" ? this.selectedShape() : null;
    const r = parseNum(this.radius.value);
    if (!shape || r === null || r < MIN_RADIUS_M) { this.radius.classList.add("rejected"); return; }
    this.radius.classList.remove("rejected");
    shape.radius_m = r;
    this.changed();
  }

  /** What is under (x, y) px: a vertex, a circle's centre or radius handle, or null. */
  hit(x, y) {
    const fence = this.fence;
    if (!fence) return null;
    let best = null, bestD = HIT_PX;
    const consider = (d, found) => { if (d <= bestD) { bestD = d; best = found; } };
    (fence.polygons ?? []).forEach((p, index) => p.vertices.forEach((v, vertex) => {
      const [sx, sy] = this.plan.toScreen(v[0], v[1]);
      consider(Math.hypot(sx - x, sy - y), { what: "vertex", kind: "polygon", index, vertex });
    }));
    (fence.circles ?? []).forEach((c, index) => {
      const [sx, sy] = this.plan.toScreen(c.center[0], c.center[1]);
      consider(Math.hypot(sx - x, sy - y), { what: "center", kind: "circle", index });
      consider(Math.hypot(sx + c.radius_m * this.plan.scale - x, sy - y), { what: "radius", kind: "circle", index });
    });
    return best;
  }

  /** The shape whose inside is under (x, y) px (circles first: they are drawn on top), or null. */
  shapeAt(x, y) {
    const fence = this.fence;
    const [n, e] = this.plan.toWorld(x, y);
    const circle = (fence?.circles ?? []).findIndex((c) => Math.hypot(n - c.center[0], e - c.center[1]) <= c.radius_m);
    if (circle >= 0) return { kind: "circle", index: circle };
    const polygon = (fence?.polygons ?? []).findIndex((p) => insidePolygon(p.vertices, n, e));
    return polygon >= 0 ? { kind: "polygon", index: polygon } : null;
  }

  pointerDown(x, y) {
    const hit = this.hit(x, y);
    if (hit) {
      this.selection = { kind: hit.kind, index: hit.index };
      this.drag = hit;
      this.renderBar();
      return true;
    }
    if (this.selection?.kind === "polygon" && this.selectedShape()) {
      this.insertVertex(x, y);
      return true;
    }
    this.selection = this.shapeAt(x, y);
    this.renderBar();
    return this.selection !== null;   // a click beside every shape pans (and deselects)
  }

  /** A vertex at (x, y) px on the selected polygon's nearest edge, dragged from there. */
  insertVertex(x, y) {
    const polygon = this.selectedShape();
    const pts = polygon.vertices.map((v) => this.plan.toScreen(v[0], v[1]));
    let edge = 0, bestD = Infinity;
    pts.forEach((a, i) => {
      const d = segmentDistance([x, y], a, pts[(i + 1) % pts.length]);
      if (d < bestD) { bestD = d; edge = i; }
    });
    const [n, e] = this.plan.toWorld(x, y);
    polygon.vertices.splice(edge + 1, 0, [round1(n), round1(e)]);
    this.drag = { what: "vertex", kind: "polygon", index: this.selection.index, vertex: edge + 1, added: true };
  }

  pointerMove(x, y) {
    const d = this.drag, fence = this.fence;
    if (!d || !fence) return;
    const [n, e] = this.plan.toWorld(x, y).map(round1);
    if (d.what === "vertex") fence.polygons[d.index].vertices[d.vertex] = [n, e];
    else if (d.what === "center") fence.circles[d.index].center = [n, e];
    else {
      const c = fence.circles[d.index];
      c.radius_m = Math.max(MIN_RADIUS_M, round1(Math.hypot(n - c.center[0], e - c.center[1])));
    }
    this.renderBar();
  }

  pointerUp(moved) {
    const d = this.drag;
    this.drag = null;
    if (d && (moved || d.added)) this.changed();
  }

  contextMenu(x, y) {
    const hit = this.hit(x, y), fence = this.fence;
    if (!hit) return;
    if (hit.what === "vertex" && fence.polygons[hit.index].vertices.length > 3) {
      fence.polygons[hit.index].vertices.splice(hit.vertex, 1);
      this.selection = { kind: "polygon", index: hit.index };
    } else {
      this.selection = { kind: hit.kind, index: hit.index };
      this.deleteShape();
      return;
    }
    this.changed();
  }

  keyDown(e) {
    if ((e.key === "Delete" || e.key === "Backspace") && this.selection) {
      e.preventDefault();
      this.deleteShape();
      return true;
    }
    if (e.key === "Escape") { this.selection = null; this.renderBar(); return true; }
    return false;
  }
}

/** The live plan view draws the flown mission's fence: GET /api/session names the mission (without its
 * extras), so its stored document is fetched once per mission and its fence set on `state.flown`. */
function followFlownFence() {
  const fences = new Map();   // mission id -> geofence (null: none), or a pending fetch
  on("session", (session) => {
    const id = session?.active ? session.mission?.id : undefined;
    if (id === undefined || id === null) return;
    const apply = () => {
      const fence = fences.get(id);
      if (state.flown?.id !== id || fence instanceof Promise || (state.flown.extras ?? {}).geofence === (fence ?? undefined)) return;
      state.flown.extras = { ...state.flown.extras, geofence: fence ?? undefined };
      emit("mission", state.mission);
    };
    if (!fences.has(id)) {
      fences.set(id, api.mission(id).then((doc) => { fences.set(id, doc.geofence ?? null); apply(); },
        () => fences.delete(id)));
    }
    queueMicrotask(apply);   // after main.js has made state.flown of this session
  });
}
