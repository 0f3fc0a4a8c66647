"""Geofences: inclusion and exclusion polygons and circles in local NED metres about the mission
origin, and their forms in files and on the wire.

- `Geofence` (pydantic, strict): `polygons` (each `inclusion`, `vertices` [[N, E], ...], at
  least 3, a non-zero area) and `circles` (each `inclusion`, `center` [N, E], `radius_m` > 0).
  `Geofence.to_array()` is the guidance kernel's form (`control.geofence`).
- QGroundControl's plan section "geoFence" (version 2: polygons with "inclusion" and "polygon"
  [[lat, lon], ...], circles with "inclusion" and "circle": {"center": [lat, lon], "radius"}):
  `geofence_from_plan`, `geofence_to_plan`.
- The MAVLink mission protocol's fence items (mission_type MAV_MISSION_TYPE_FENCE):
  MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION / _EXCLUSION (param1 the polygon's vertex count,
  param2 an inclusion polygon's group) and MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION / _EXCLUSION
  (param1 the radius), in MAV_FRAME_GLOBAL with lat/lon in 1e-7 deg: `fence_items`,
  `fence_from_items`.

An origin is a `telemetry.missions.GeodeticOrigin` (lat_deg, lon_deg, alt_m) or a (lat_deg,
lon_deg, alt_m) tuple; latitude/longitude are converted with pymap3d about it, as the missions.
A bad section raises `GeofenceError` (a ValueError) naming the key path. pymap3d and pymavlink
are imported only when a conversion needs them: a scenario's fence (telemetry.scenario) costs a
headless `simulate` none of their start-up time.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Annotated, Any

import numpy as np
from pydantic import AfterValidator, Field, ValidationError

from control.geofence import fence_rows, shape_names
from telemetry.documents import MAX_RANGE_M, StrictModel, describe_validation_error, fixed_list

if TYPE_CHECKING:
    from telemetry.mavlink.mission import MissionItem

PLAN_FENCE_VERSION = 2
MAX_FENCE_VERTICES = 1000
"""Vertices and circles of one fence, at most."""
# MAVLink's numbers (common.xml), written here so that a scenario's fence does not import pymavlink
FENCE_FRAME = 0  # MAV_FRAME_GLOBAL
FENCE_MISSION_TYPE = 1  # MAV_MISSION_TYPE_FENCE
POLYGON_COMMANDS = {True: 5001, False: 5002}  # MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, _EXCLUSION
CIRCLE_COMMANDS = {True: 5003, False: 5004}  # MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, _EXCLUSION


class GeofenceError(ValueError):
    """A geofence that cannot be used; str() is one line naming the key path."""


def _within_range(point: list[float]) -> list[float]:
    if max(abs(point[0]), abs(point[1])) > MAX_RANGE_M:
        raise ValueError(f"must be within {MAX_RANGE_M:g} m north and east of the origin")
    return point


FencePoint = Annotated[fixed_list(float, 2), AfterValidator(_within_range)]
"""[N, E] in metres about the origin."""


def _polygon_area(vertices: list[list[float]]) -> float:
    return 0.5 * abs(sum(a[0] * b[1] - b[0] * a[1] for a, b in zip(vertices, vertices[1:] + vertices[:1])))


def _has_area(vertices: list[list[float]]) -> list[list[float]]:
    if _polygon_area(vertices) < 1e-6:
        raise ValueError("the polygon's vertices enclose no area")
    return vertices


class FencePolygon(StrictModel):
    """An inclusion (fly only inside) or exclusion (never inside) polygon, closed implicitly."""

    inclusion: bool
    vertices: Annotated[list[FencePoint], Field(min_length=3, max_length=MAX_FENCE_VERTICES),
                        AfterValidator(_has_area)]


class FenceCircle(StrictModel):
    """An inclusion or exclusion circle."""

    inclusion: bool
    center: FencePoint
    radius_m: Annotated[float, Field(gt=0, le=MAX_RANGE_M)]


class Geofence(StrictModel):
    """The fence of a mission (empty lists: no fence)."""

    polygons: list[FencePolygon] = []
    circles: list[FenceCircle] = []

    def is_empty(self) -> bool:
        """True when it has no shape."""
        return not self.polygons and not self.circles

    def to_array(self) -> np.ndarray:
        """The guidance kernel's fence array (control.geofence: polygons first, then circles)."""
        return fence_rows(((p.inclusion, p.vertices) for p in self.polygons),
                          ((c.inclusion, c.center, c.radius_m) for c in self.circles))

    def shape_names(self) -> list[str]:
        """How each shape of `to_array` (by its index) is named to the operator."""
        return shape_names(self.to_array())


def parse_geofence(data: Any) -> Geofence:
    """A `Geofence` from its JSON form; GeofenceError naming the key path."""
    try:
        return Geofence.model_validate(data)
    except ValidationError as exc:
        raise GeofenceError(describe_validation_error(exc)) from None


def _origin(origin: Any) -> tuple[float, float, float]:
    if hasattr(origin, "lat_deg"):
        return float(origin.lat_deg), float(origin.lon_deg), float(origin.alt_m)
    lat, lon, alt = origin
    return float(lat), float(lon), float(alt)


def _to_ne(lat: float, lon: float, origin: tuple[float, float, float]) -> list[float]:
    import pymap3d

    north, east, _ = pymap3d.geodetic2ned(lat, lon, origin[2], *origin)
    return [float(north), float(east)]


def _to_latlon(point: list[float], origin: tuple[float, float, float]) -> list[float]:
    import pymap3d

    lat, lon, _ = pymap3d.ned2geodetic(point[0], point[1], 0.0, *origin)
    return [float(lat), float(lon)]


def _latlon(value: Any, path: str) -> tuple[float, float]:
    ok = (isinstance(value, list) and len(value) in (2, 3)
          and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value))
    if not ok or not (-90 <= value[0] <= 90 and -180 <= value[1] <= 180):
        raise GeofenceError(f"{path}: expected [latitude, longitude] in degrees, got {value!r}"[:200])
    return float(value[0]), float(value[1])


def _entries(section: dict, key: str, path: str) -> list[dict]:
    entries = section.get(key, [])
    if not isinstance(entries, list) or not all(isinstance(e, dict) for e in entries):
        raise GeofenceError(f"{path}.{key}: expected a list of objects")
    return entries


def _inclusion(entry: dict, path: str) -> bool:
    value = entry.get("inclusion", True)
    if not isinstance(value, bool):
        raise GeofenceError(f"{path}.inclusion: expected true or false")
    return value


def geofence_from_plan(geo_fence: Any, origin: Any, path: str = "geoFence") -> Geofence:
    """A QGroundControl plan's "geoFence" section (version 2) as a Geofence about `origin`."""
    if not isinstance(geo_fence, dict):
        raise GeofenceError(f"{path}: expected an object")
    version = geo_fence.get("version", PLAN_FENCE_VERSION)
    if version != PLAN_FENCE_VERSION:
        raise GeofenceError(f"{path}.version: only version {PLAN_FENCE_VERSION} is read, got {version!r}")
    o = _origin(origin)
    polygons = []
    for i, entry in enumerate(_entries(geo_fence, "polygons", path)):
        where = f"{path}.polygons[{i}]"
        vertices = entry.get("polygon")
        if not isinstance(vertices, list):
            raise GeofenceError(f"{where}.polygon: expected a list of [latitude, longitude]")
        polygons.append({"inclusion": _inclusion(entry, where),
                         "vertices": [_to_ne(*_latlon(v, f"{where}.polygon[{k}]"), o) for k, v in enumerate(vertices)]})
    circles = []
    for i, entry in enumerate(_entries(geo_fence, "circles", path)):
        where = f"{path}.circles[{i}]"
        circle = entry.get("circle")
        if not isinstance(circle, dict):
            raise GeofenceError(f"{where}.circle: expected an object with center and radius")
        radius = circle.get("radius")
        if isinstance(radius, bool) or not isinstance(radius, (int, float)):
            raise GeofenceError(f"{where}.circle.radius: expected a number of metres")
        circles.append({"inclusion": _inclusion(entry, where),
                        "center": _to_ne(*_latlon(circle.get("center"), f"{where}.circle.center"), o),
                        "radius_m": float(radius)})
    try:
        return Geofence.model_validate({"polygons": polygons, "circles": circles})
    except ValidationError as exc:
        raise GeofenceError(f"{path}.{describe_validation_error(exc)}") from None


def geofence_to_plan(fence: Geofence, origin: Any) -> dict:
    """The fence as a QGroundControl plan's "geoFence" section (version 2) about `origin`."""
    o = _origin(origin)
    return {
        "circles": [{"circle": {"center": _to_latlon(c.center, o), "radius": c.radius_m},
                     "inclusion": c.inclusion, "version": 1} for c in fence.circles],
        "polygons": [{"inclusion": p.inclusion, "polygon": [_to_latlon(v, o) for v in p.vertices],
                      "version": 1} for p in fence.polygons],
        "version": PLAN_FENCE_VERSION,
    }


def fence_items(fence: Geofence, origin: Any) -> list[MissionItem]:
    """The fence as MAVLink fence mission items (seq from 0; polygons, then circles)."""
    from telemetry.mavlink.mission import MissionItem

    o = _origin(origin)
    items: list[MissionItem] = []

    def add(command: int, point: list[float], param1: float, param2: float) -> None:
        lat, lon = _to_latlon(point, o)
        items.append(MissionItem(len(items), FENCE_FRAME, command, int(round(lat * 1e7)),
                                 int(round(lon * 1e7)), 0.0, param1=param1, param2=param2))

    for group, polygon in enumerate(fence.polygons):
        for vertex in polygon.vertices:
            add(POLYGON_COMMANDS[polygon.inclusion], vertex, float(len(polygon.vertices)),
                float(group) if polygon.inclusion else 0.0)
    for group, circle in enumerate(fence.circles):
        add(CIRCLE_COMMANDS[circle.inclusion], circle.center, circle.radius_m,
            float(group) if circle.inclusion else 0.0)
    return items


def fence_from_items(items: list[MissionItem], origin: Any) -> Geofence:
    """A Geofence from MAVLink fence items (as `fence_items` writes them, or any vehicle's)."""
    o = _origin(origin)
    polygons, circles = [], []
    inclusion_of = {cmd: inc for inc, cmd in POLYGON_COMMANDS.items()}
    circle_of = {cmd: inc for inc, cmd in CIRCLE_COMMANDS.items()}
    k = 0
    while k < len(items):
        item = items[k]
        point = _to_ne(item.x * 1e-7, item.y * 1e-7, o)
        if item.command in circle_of:
            circles.append({"inclusion": circle_of[item.command], "center": point, "radius_m": float(item.param1)})
            k += 1
            continue
        if item.command not in inclusion_of:
            raise GeofenceError(f"fence item {item.seq}: command {item.command} is not a fence item")
        count = int(item.param1)
        group = items[k:k + count]
        if count < 3 or len(group) < count or any(g.command != item.command for g in group):
            raise GeofenceError(f"fence item {item.seq}: a polygon of {count} vertices is not complete")
        polygons.append({"inclusion": inclusion_of[item.command],
                         "vertices": [_to_ne(g.x * 1e-7, g.y * 1e-7, o) for g in group]})
        k += count
    try:
        return Geofence.model_validate({"polygons": polygons, "circles": circles})
    except ValidationError as exc:
        raise GeofenceError(f"fence items: {describe_validation_error(exc)}") from None
