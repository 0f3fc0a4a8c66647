"""Missions: the project's own JSON format, QGroundControl `.plan` files and `QGC WPL 110`
waypoint files.

A `Mission` holds waypoints in local NED metres about the geodetic origin (the GPS base
antenna), at or above the ground (D <= 0), and the guidance settings. Latitude/longitude files
are converted with pymap3d (geodetic2ned / ned2geodetic, WGS-84) about that origin; a round
trip NED -> file -> NED keeps every waypoint to well under 1 cm.

The airship flies MAV_CMD_NAV_WAYPOINT items in frame 0 (global, altitude AMSL) or 3 (global,
altitude relative to home), without hold time, continuing automatically. Every other item
(takeoff, land, loiter, ROI, DO_* commands, surveys and other ComplexItems, other frames) is
reported in one `MissionError` listing the items, never dropped. A waypoint's acceptance
radius (param 2) becomes the mission's switching radius when all agree; pass radius and yaw
(params 3, 4) are ignored: the guidance law chooses the heading.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import PurePath
from typing import Annotated, Any, Literal

import numpy as np
import pymap3d
from pydantic import Field, ValidationError

from control.guidance import GuidanceConfig
from telemetry.documents import (
    MAX_WAYPOINTS,
    GuidanceSettings,
    StrictModel,
    Waypoints,
    describe_validation_error,
    describe_value,
    loads_json,
)
from telemetry.mavlink.dialect import mavlink

FLYABLE_FRAMES = (mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT)
WPL_HEADER = "QGC WPL 110"
PLAN_GROUND_STATION = "airship-gs"
ORIGIN_ALT_RANGE_M = (-1000.0, 10000.0)  # the geodetic origin's altitude (AMSL)
MAX_LISTED = 10
"""Unflyable items named in one error message; the rest are counted."""


class MissionError(ValueError):
    """A mission that cannot be used; str() is one line naming the field or the items."""


class GeodeticOrigin(StrictModel):
    """The origin of the local NED frame: WGS-84 latitude/longitude in degrees and altitude
    in metres, in the same datum as the files' altitudes (QGroundControl: AMSL)."""

    lat_deg: Annotated[float, Field(ge=-90, le=90)]
    lon_deg: Annotated[float, Field(ge=-180, le=180)]
    alt_m: Annotated[float, Field(ge=ORIGIN_ALT_RANGE_M[0], le=ORIGIN_ALT_RANGE_M[1])]


class Mission(GuidanceSettings):
    """A named waypoint list in local NED metres with its guidance settings."""

    name: Annotated[str, Field(min_length=1, max_length=200)]
    waypoints: Waypoints
    origin: GeodeticOrigin | None = None


RECORD_KEYS = ("id", "created_at", "updated_at")
"""What the ground station's export adds to a mission document: ignored when it is read back."""


def parse_mission(data: Any, max_waypoints: int = MAX_WAYPOINTS) -> Mission:
    """Validate a mission in the project's format (already parsed JSON)."""
    if isinstance(data, dict):
        data = {k: v for k, v in data.items() if k not in RECORD_KEYS}
    try:
        return Mission.model_validate(data, context={"max_waypoints": max_waypoints})
    except ValidationError as exc:
        raise MissionError(describe_validation_error(exc)) from None


def load_mission(text: str | bytes, max_waypoints: int = MAX_WAYPOINTS) -> Mission:
    """Parse and validate a mission JSON document in the project's format."""
    return parse_mission(_json(text), max_waypoints)


def mission_to_json(mission: Mission) -> str:
    """The project's own format (floats written exactly)."""
    return mission.model_dump_json(indent=2, exclude_none=True)


def _json(text: str | bytes) -> Any:
    try:
        return loads_json(text)
    except ValueError as exc:
        raise MissionError(str(exc)) from None


# --- items of the geodetic formats -------------------------------------------------------

@dataclass(frozen=True)
class _Item:
    """One mission item of a .plan or WPL file, as far as the airship cares."""

    label: str  # where it is in the file, for messages
    command: int
    frame: int
    params: tuple[float, float, float, float]  # NaN for null
    lat: float
    lon: float
    alt: float
    auto_continue: bool


def _enum_name(enum: str, value: int) -> str:
    entry = mavlink.enums[enum].get(value)
    return f"{entry.name} ({value})" if entry is not None else f"{enum} {value}"


def _why_unflyable(item: _Item) -> str | None:
    if item.command != mavlink.MAV_CMD_NAV_WAYPOINT:
        return _enum_name("MAV_CMD", item.command)
    if item.frame not in FLYABLE_FRAMES:
        return f"waypoint in frame {_enum_name('MAV_FRAME', item.frame)}"
    hold = item.params[0]
    if not math.isnan(hold) and hold != 0:
        return f"waypoint with a hold time of {hold:g} s"
    if not item.auto_continue:
        return "waypoint without autoContinue"
    return None


def _check_flyable(entries: list[_Item | str], where: str) -> list[_Item]:
    """The items, or MissionError listing every one the airship cannot fly. An entry that is
    a string already says why its item cannot be flown."""
    reasons = [entry if isinstance(entry, str) else f"{entry.label}: {why}" for entry in entries
               if isinstance(entry, str) or (why := _why_unflyable(entry)) is not None]
    if reasons:
        listed = "; ".join(reasons[:MAX_LISTED])
        more = f"; and {len(reasons) - MAX_LISTED} more" if len(reasons) > MAX_LISTED else ""
        raise MissionError(
            f"{where}: {len(reasons)} item(s) the airship cannot fly: {listed}{more} (it flies "
            "MAV_CMD_NAV_WAYPOINT items in frame 0 or 3 only; remove or replace these)")
    return [entry for entry in entries if isinstance(entry, _Item)]


def _check_position(label: str, lat: float, lon: float, alt: float) -> None:
    for name, value, bound in (("latitude", lat, 90), ("longitude", lon, 180)):
        if not math.isfinite(value) or abs(value) > bound:
            raise MissionError(f"{label}: {name} must be within [-{bound}, {bound}] degrees, "
                               f"got {describe_value(value)}")
    if not math.isfinite(alt):
        raise MissionError(f"{label}: altitude must be a finite number, got "
                           f"{describe_value(alt)}")


def _switch_radius(items: list[_Item]) -> float | None:
    """The acceptance radius (param 2) shared by every waypoint, or None when none is set."""
    radii = {item.params[1] for item in items
             if not math.isnan(item.params[1]) and item.params[1] > 0}
    if len(radii) > 1:
        raise MissionError("acceptance radius (param 2) differs between waypoints ("
                           + ", ".join(f"{r:g} m" for r in sorted(radii))
                           + "); the airship switches waypoints at one radius")
    return radii.pop() if radii else None


def _items_to_mission(items: list[_Item], where: str, home: GeodeticOrigin | None,
                      origin: GeodeticOrigin | None, name: str, max_waypoints: int,
                      settings: dict[str, Any] | None = None) -> Mission:
    """Flyable items as a Mission in local NED about `origin` (default: `home`), with the
    guidance `settings` the file carries."""
    if len(items) < 2:
        raise MissionError(f"{where}: expected at least 2 waypoints, got {len(items)}")
    origin = origin or home
    if origin is None:
        raise MissionError("origin: the file has no home position; give the geodetic origin "
                           "(the GPS base antenna position)")
    home_alt = home.alt_m if home is not None else origin.alt_m
    for item in items:
        _check_position(item.label, item.lat, item.lon, item.alt)
    relative = np.array([item.frame == mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT for item in items])
    alt = np.array([item.alt for item in items]) + np.where(relative, home_alt, 0.0)
    north, east, down = pymap3d.geodetic2ned(
        np.array([item.lat for item in items]), np.array([item.lon for item in items]), alt,
        origin.lat_deg, origin.lon_deg, origin.alt_m)
    waypoints = np.column_stack([north, east, down])
    for item, d in zip(items, waypoints[:, 2]):
        if d > 0:
            raise MissionError(f"{item.label}: the waypoint is {d:.2f} m below the origin "
                               "(D > 0); waypoints must be at or above the ground")
    return parse_mission({"name": name, "waypoints": waypoints.tolist(),
                          "switch_radius_m": _switch_radius(items),
                          "origin": origin.model_dump(), **(settings or {})}, max_waypoints)


def _export_positions(mission: Mission, origin: GeodeticOrigin | None
                      ) -> tuple[GeodeticOrigin, np.ndarray, np.ndarray, np.ndarray]:
    """Origin, then latitude, longitude and altitude above the origin of every waypoint."""
    origin = origin or mission.origin
    if origin is None:
        raise MissionError("origin: the mission has no geodetic origin; give one (the GPS "
                           "base antenna position) to export latitudes and longitudes")
    ned = np.array(mission.waypoints, dtype=float)
    lat, lon, alt = pymap3d.ned2geodetic(ned[:, 0], ned[:, 1], ned[:, 2],
                                         origin.lat_deg, origin.lon_deg, origin.alt_m)
    return origin, np.atleast_1d(lat), np.atleast_1d(lon), np.atleast_1d(alt) - origin.alt_m


def _origin_from(label: str, lat: Any, lon: Any, alt: Any) -> GeodeticOrigin:
    values = []
    for value in (lat, lon, alt):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise MissionError(f"{label}: expected numbers [lat, lon, alt], got "
                               f"{describe_value(value)}")
        values.append(float(value))
    _check_position(label, *values)
    try:
        return GeodeticOrigin(lat_deg=values[0], lon_deg=values[1], alt_m=values[2])
    except ValidationError as exc:
        raise MissionError(f"{label}.{describe_validation_error(exc)}") from None


# --- QGroundControl .plan ----------------------------------------------------------------

_KIND_NAMES = {dict: "an object", list: "a list", int: "an integer"}


def _field(obj: dict[str, Any], key: str, kind: type, path: str) -> Any:
    """obj[key], which must be present and of `kind` (dict, list or int)."""
    if key not in obj:
        raise MissionError(f"{path}{key}: is required")
    value = obj[key]
    if isinstance(value, bool) or not isinstance(value, kind):
        raise MissionError(f"{path}{key}: must be {_KIND_NAMES[kind]}, got "
                           f"{describe_value(value)}")
    return value


def _plan_param(value: Any, path: str) -> float:
    if value is None:
        return math.nan
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MissionError(f"{path}: must be a number or null, got {describe_value(value)}")
    return float(value)


def _plan_item(index: int, raw: Any) -> _Item | str:
    """A SimpleItem, or the reason a non-simple item cannot be flown."""
    path = f"mission.items[{index}]"
    if not isinstance(raw, dict):
        raise MissionError(f"{path}: must be an object, got {describe_value(raw)}")
    kind = raw.get("type")
    if kind == "ComplexItem":
        return f"{path}: ComplexItem {raw.get('complexItemType', '?')!r}"
    if kind != "SimpleItem":
        return f"{path}: item type {describe_value(kind)}"
    command = _field(raw, "command", int, path + ".")
    frame = _field(raw, "frame", int, path + ".")
    params = _field(raw, "params", list, path + ".")
    if len(params) != 7:
        raise MissionError(f"{path}.params: expected 7 values, got {len(params)}")
    values = [_plan_param(v, f"{path}.params[{i}]") for i, v in enumerate(params)]
    auto_continue = raw.get("autoContinue", True)
    if not isinstance(auto_continue, bool):
        raise MissionError(f"{path}.autoContinue: must be true or false, got "
                           f"{describe_value(auto_continue)}")
    return _Item(path, command, frame, tuple(values[:4]), *values[4:], auto_continue=auto_continue)


def plan_to_mission(text: str | bytes, name: str = "QGroundControl plan",
                    origin: GeodeticOrigin | None = None,
                    max_waypoints: int = MAX_WAYPOINTS) -> Mission:
    """A QGroundControl .plan as a Mission about `origin` (default: its plannedHomePosition)."""
    return _plan_to_mission(_json(text), name, origin, max_waypoints)


def _plan_to_mission(plan: Any, name: str, origin: GeodeticOrigin | None,
                     max_waypoints: int) -> Mission:
    if not isinstance(plan, dict):
        raise MissionError(f"(document): must be an object, got {describe_value(plan)}")
    if plan.get("fileType") != "Plan":
        raise MissionError("fileType: must be 'Plan', got "
                           + describe_value(plan.get("fileType")))
    if type(plan.get("version")) is not int or plan["version"] != 1:
        raise MissionError("version: unsupported plan version "
                           f"{describe_value(plan.get('version'))} (expected 1)")
    mission = _field(plan, "mission", dict, "")
    items = _field(mission, "items", list, "mission.")
    if len(items) > max_waypoints:
        raise MissionError(f"mission.items: {len(items)} items, at most {max_waypoints} "
                           "waypoints allowed")
    _reject_fence_and_rally(plan)
    flyable = _check_flyable([_plan_item(i, raw) for i, raw in enumerate(items)],
                             "mission.items")
    home = mission.get("plannedHomePosition")
    if home is not None:
        if not isinstance(home, list) or len(home) != 3:
            raise MissionError("mission.plannedHomePosition: expected [lat, lon, alt], got "
                               f"{describe_value(home)}")
        home = _origin_from("mission.plannedHomePosition", *home)
    return _items_to_mission(flyable, "mission.items", home, origin, name, max_waypoints,
                             _own_plan_settings(plan, mission))


def _own_plan_settings(plan: dict[str, Any], mission: dict[str, Any]) -> dict[str, Any]:
    """The guidance law and speed of a plan this ground station wrote (another ground
    station's cruiseSpeed is its vehicle's, not the airship's)."""
    if plan.get("groundStation") != PLAN_GROUND_STATION:
        return {}
    return {"guidance": plan.get("guidance", "dynamic"), "u_d_mps": mission.get("cruiseSpeed")}


def _reject_fence_and_rally(plan: dict[str, Any]) -> None:
    """Geofences and rally points cannot be honoured; dropping them would be unsafe."""
    fence = _field(plan, "geoFence", dict, "") if "geoFence" in plan else {}
    rally = _field(plan, "rallyPoints", dict, "") if "rallyPoints" in plan else {}
    if fence.get("polygons") or fence.get("circles"):
        raise MissionError("geoFence: geofences are not supported by the airship's guidance; "
                           "remove them from the plan")
    if rally.get("points"):
        raise MissionError("rallyPoints: rally points are not supported by the airship's "
                           "guidance; remove them from the plan")


def mission_to_plan(mission: Mission, origin: GeodeticOrigin | None = None) -> str:
    """A QGroundControl .plan (vehicleType 7, airship) about `origin` (default: the
    mission's), with the origin as planned home and altitudes relative to it (frame 3)."""
    origin, lat, lon, rel_alt = _export_positions(mission, origin)
    radius = mission.switch_radius_m or 0
    items = [{
        "AMSLAltAboveTerrain": None,
        "Altitude": float(h),
        "AltitudeMode": 1,  # relative to home
        "autoContinue": True,
        "command": mavlink.MAV_CMD_NAV_WAYPOINT,
        "doJumpId": i + 1,
        "frame": mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
        "params": [0, radius, 0, None, float(la), float(lo), float(h)],
        "type": "SimpleItem",
    } for i, (la, lo, h) in enumerate(zip(lat, lon, rel_alt))]
    speed = mission.u_d_mps or GuidanceConfig().u_d_mps
    plan = {
        "fileType": "Plan",
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "groundStation": PLAN_GROUND_STATION,
        "guidance": mission.guidance,  # read back by this ground station only
        "mission": {
            "cruiseSpeed": speed,
            "firmwareType": mavlink.MAV_AUTOPILOT_GENERIC,
            "globalPlanAltitudeMode": 1,
            "hoverSpeed": speed,
            "items": items,
            "plannedHomePosition": [origin.lat_deg, origin.lon_deg, origin.alt_m],
            "vehicleType": mavlink.MAV_TYPE_AIRSHIP,
            "version": 2,
        },
        "rallyPoints": {"points": [], "version": 2},
        "version": 1,
    }
    return json.dumps(plan, indent=4) + "\n"


# --- QGC WPL 110 -------------------------------------------------------------------------

_WPL_FIELDS = ("index", "current", "frame", "command", "param1", "param2", "param3", "param4",
               "latitude", "longitude", "altitude", "autocontinue")


def _wpl_line(number: int, line: str) -> tuple[int, _Item]:
    fields = line.split()
    if len(fields) != len(_WPL_FIELDS):
        raise MissionError(f"line {number}: expected {len(_WPL_FIELDS)} tab-separated fields, "
                           f"got {len(fields)}")
    values: list[float] = []
    for i, (name, text) in enumerate(zip(_WPL_FIELDS, fields)):
        try:
            values.append(float(text) if 4 <= i <= 10 else int(text))
        except ValueError:
            kind = "a number" if 4 <= i <= 10 else "an integer"
            raise MissionError(f"line {number}: {name} must be {kind}, got {text!r}") from None
    seq, _current, frame, command = (int(v) for v in values[:4])
    return seq, _Item(f"line {number} (item {seq})", command, frame, tuple(values[4:8]),
                      *values[8:11], auto_continue=bool(values[11]))


def wpl_to_mission(text: str | bytes, name: str = "QGC WPL mission",
                   origin: GeodeticOrigin | None = None,
                   max_waypoints: int = MAX_WAYPOINTS) -> Mission:
    """A `QGC WPL 110` file as a Mission. Item 0 is the home position (as Mission Planner
    and QGroundControl write it): the default origin and the reference of relative altitudes;
    items 1.. are the waypoints."""
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8-sig")
        except UnicodeDecodeError as exc:
            raise MissionError(f"not UTF-8 text: {exc.reason} at byte {exc.start}") from None
    lines = text.lstrip("\ufeff").splitlines()
    if not lines or lines[0].strip() != WPL_HEADER:
        first = lines[0].strip()[:40] if lines else ""
        raise MissionError(f"line 1: expected {WPL_HEADER!r}, got {first!r}")
    numbered = [(n, line) for n, line in enumerate(lines[1:], start=2) if _is_item(line)]
    if len(numbered) - 1 > max_waypoints:
        raise MissionError(f"items: {len(numbered) - 1} waypoints after the home position, "
                           f"at most {max_waypoints} allowed")
    items: list[_Item] = []
    for number, line in numbered:
        seq, item = _wpl_line(number, line)
        if seq != len(items):
            raise MissionError(f"line {number}: index {seq}, expected {len(items)}")
        items.append(item)
    if not items:
        raise MissionError("items: the file has no items (item 0 is the home position)")
    home_item = items[0]
    if home_item.frame != mavlink.MAV_FRAME_GLOBAL:
        raise MissionError(f"{home_item.label}: the home position must be in frame "
                           f"{_enum_name('MAV_FRAME', mavlink.MAV_FRAME_GLOBAL)}, got frame "
                           f"{home_item.frame}")
    home = _origin_from(home_item.label, home_item.lat, home_item.lon, home_item.alt)
    flyable = _check_flyable(list(items[1:]), "items")
    return _items_to_mission(flyable, "items", home, origin, name, max_waypoints)


def _is_item(line: str) -> bool:
    stripped = line.strip()
    return bool(stripped) and not stripped.startswith("#")


def mission_to_wpl(mission: Mission, origin: GeodeticOrigin | None = None) -> str:
    """A `QGC WPL 110` file: item 0 the origin as home (frame 0), then the waypoints with
    altitudes relative to it (frame 3). Latitudes/longitudes to 1e-10 degree (0.01 mm)."""
    origin, lat, lon, rel_alt = _export_positions(mission, origin)
    radius = mission.switch_radius_m or 0
    cmd, rel = mavlink.MAV_CMD_NAV_WAYPOINT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
    lines = [WPL_HEADER,
             f"0\t1\t{mavlink.MAV_FRAME_GLOBAL}\t{cmd}\t0\t0\t0\t0\t{origin.lat_deg:.10f}\t"
             f"{origin.lon_deg:.10f}\t{origin.alt_m:.6f}\t1"]
    lines += [f"{i}\t0\t{rel}\t{cmd}\t0\t{radius:g}\t0\t0\t{la:.10f}\t{lo:.10f}\t{h:.6f}\t1"
              for i, (la, lo, h) in enumerate(zip(lat, lon, rel_alt), start=1)]
    return "\n".join(lines) + "\n"


# --- format detection --------------------------------------------------------------------

MissionFormat = Literal["json", "plan", "wpl"]


def import_mission(content: str | bytes, filename: str | None = None,
                   origin: GeodeticOrigin | None = None,
                   max_waypoints: int = MAX_WAYPOINTS) -> Mission:
    """A mission file of any supported format, told apart by its content: `QGC WPL 110`
    text, a QGroundControl plan (a JSON object with "fileType"), or the project's JSON.
    Plan and WPL missions are named after `filename`."""
    head = content[:64].decode("utf-8", "replace") if isinstance(content, bytes) else content[:64]
    names = {"name": PurePath(filename).stem} if filename else {}
    if head.lstrip("\ufeff \t\r\n").startswith("QGC WPL"):
        return wpl_to_mission(content, origin=origin, max_waypoints=max_waypoints, **names)
    data = _json(content)
    if isinstance(data, dict) and "fileType" in data:
        return _plan_to_mission(data, names.get("name", "QGroundControl plan"), origin,
                                max_waypoints)
    return parse_mission(data, max_waypoints)


def export_mission(mission: Mission, fmt: MissionFormat,
                   origin: GeodeticOrigin | None = None) -> str:
    """The mission as text in `fmt`."""
    if fmt == "plan":
        return mission_to_plan(mission, origin)
    if fmt == "wpl":
        return mission_to_wpl(mission, origin)
    return mission_to_json(mission)
