"""Missions: the project's own JSON format, QGroundControl `.plan` files and `QGC WPL 110`
waypoint files.

A `Mission` holds waypoints in local NED metres about the geodetic origin (the GPS base
antenna), at or above the ground (D <= 0), the guidance settings, and the timeline the
waypoints alone cannot say: per-waypoint leg speeds and holds, a loop, a geofence. A mission read
from a file keeps the file's items as they came with what the import made of each (`items`,
the conversion report), so that an export writes them back while the mission still flies what
they make (else it writes its waypoints with their holds, speeds and loop). Latitude/longitude
are converted with pymap3d (geodetic2ned / ned2geodetic, WGS-84) about the origin; a round trip
NED -> file -> NED keeps every waypoint to well under 1 cm.

The items become what an airship can fly as `telemetry.mission_items` describes; a plan's
ComplexItem (survey, corridor scan) flies its inner items in place. Refused, all in one
`MissionError`: the items that cannot be flown and a plan's geofence that cannot be read. A
plan's rally points are ignored (the airship has no rally-point failsafe) and said so in the
report.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import PurePath
from typing import Annotated, Any, Literal

import numpy as np
import pymap3d
from pydantic import Field, ValidationError, model_validator

from control.guidance import GuidanceConfig
from telemetry.documents import (
    MAX_WAYPOINTS,
    MIN_LEG_M,
    GuidanceSettings,
    NonNegativeFloat,
    Waypoints,
    describe_validation_error,
    describe_value,
    loads_json,
    rule_error,
)
from telemetry.geofence import Geofence, GeofenceError, geofence_from_plan, geofence_to_plan
from telemetry.mavlink.dialect import mavlink
from telemetry.mavlink.mission import MissionItem
from telemetry.mission_items import (
    ABSOLUTE_FRAMES,
    MAX_SPEED_MPS,
    RELATIVE_FRAMES,
    TERRAIN_FRAMES,
    FileItem,
    GeodeticOrigin,
    MissionError,
    MissionItemRecord,
    check_position,
    check_two_waypoints,
    convert_items,
    enum_name,
    refuse_unflyable,
)

M = mavlink
WPL_HEADER = "QGC WPL 110"
PLAN_GROUND_STATION = "airship-gs"
MAX_FILE_ITEMS = 10 * MAX_WAYPOINTS
"""A file's items, at most (a survey's camera items outnumber its waypoints)."""
PLAN_ALTITUDE_MODES = {**dict.fromkeys(RELATIVE_FRAMES, 1), **dict.fromkeys(ABSOLUTE_FRAMES, 2),
                       **dict.fromkeys(TERRAIN_FRAMES, 4)}
"""QGroundControl's AltitudeMode of a frame (relative 1, absolute 2, terrain frame 4)."""


LegSpeed = Annotated[float, Field(gt=0, le=MAX_SPEED_MPS)]


class Mission(GuidanceSettings):
    """A named waypoint list in local NED metres with its guidance settings and timeline."""

    name: Annotated[str, Field(min_length=1, max_length=200)]
    waypoints: Waypoints
    origin: GeodeticOrigin | None = None
    leg_speeds_mps: list[LegSpeed | None] | None = None
    """Per waypoint: the speed u_d of the wayline leaving it (None: the mission's u_d)."""
    holds_s: list[NonNegativeFloat] | None = None
    """Per waypoint: seconds to hover there once reached."""
    loop_to: Annotated[int, Field(ge=0)] | None = None
    """After the last waypoint fly on to this one again, for ever."""
    geofence: Geofence | None = None
    home: GeodeticOrigin | None = None
    """The file's home (plannedHomePosition, WPL item 0): the reference of relative altitudes."""
    items: Annotated[list[MissionItemRecord], Field(max_length=MAX_FILE_ITEMS)] | None = None
    """The file's items as they came, each with what it became (the conversion report)."""

    @model_validator(mode="after")
    def _check_timeline(self) -> Mission:
        n = len(self.waypoints)
        for key in ("leg_speeds_mps", "holds_s"):
            values = getattr(self, key)
            if values is not None and len(values) != n:
                raise rule_error(key, f"expected one value per waypoint ({n}), got {len(values)}")
        if self.loop_to is not None:
            if self.loop_to >= n - 1:
                raise rule_error("loop_to", f"must be a waypoint before the last ({n - 1}), got "
                                 f"{self.loop_to}")
            if math.dist(self.waypoints[-1], self.waypoints[self.loop_to]) < MIN_LEG_M:
                raise rule_error("loop_to", f"waypoint {self.loop_to} is the last waypoint's "
                                 "point: the loop's wayline needs a length")
        return self


EXTRA_FIELDS = ("leg_speeds_mps", "holds_s", "loop_to", "geofence", "home", "items")
"""A Mission's fields beyond its waypoints, origin and guidance settings (all optional)."""


def conversion_report(mission: Mission) -> list[dict[str, Any]]:
    """What the import made of each item of the file: label, command, what it became, flown or
    not, notes, and whether it sits inside the ComplexItem before it (empty: no file)."""
    return [{"label": r.label, "command": r.name, "became": r.became, "flown": r.flown,
             "notes": r.notes, "inner": r.inner} for r in mission.items or []]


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


def items_to_mission(items: Sequence[FileItem], origin: GeodeticOrigin, name: str,
                     where: str = "items", home: GeodeticOrigin | None = None,
                     max_waypoints: int = MAX_WAYPOINTS) -> Mission:
    """Mission items (a file's, a MAVLink upload's; without the home row) as a Mission in NED
    about `origin`, relative altitudes above `home` (default: the origin), with the conversion
    report in `items`. MissionError lists every item the airship cannot fly."""
    fields, reasons = convert_items(items, origin, home, max_waypoints)
    refuse_unflyable(reasons, where)
    check_two_waypoints(fields, where)
    return parse_mission({"name": name, "origin": origin.model_dump(),
                          "home": None if home is None else home.model_dump(), **fields},
                         max_waypoints)


def _origin_from(label: str, lat: Any, lon: Any, alt: Any) -> GeodeticOrigin:
    values = []
    for value in (lat, lon, alt):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise MissionError(f"{label}: expected numbers [lat, lon, alt], got "
                               f"{describe_value(value)}")
        values.append(float(value))
    check_position(label, *values)
    try:
        return GeodeticOrigin(lat_deg=values[0], lon_deg=values[1], alt_m=values[2])
    except ValidationError as exc:
        raise MissionError(f"{label}.{describe_validation_error(exc)}") from None


def _unchanged_items(mission: Mission) -> list[MissionItemRecord] | None:
    """The file's items when the mission still flies what they make (else None: it was edited)."""
    if mission.items is None or mission.origin is None:
        return None
    try:
        fields, reasons = convert_items([r.file_item() for r in mission.items if r.command is not None],
                                        mission.origin, mission.home, len(mission.waypoints) + 1)
    except MissionError:  # items that no longer make a mission (a document edited by hand)
        return None
    if reasons or len(fields["waypoints"]) != len(mission.waypoints):
        return None
    same = (np.allclose(fields["waypoints"], mission.waypoints, rtol=0, atol=1e-3)
            and fields.get("loop_to") == mission.loop_to
            and fields.get("holds_s") == mission.holds_s
            and fields.get("leg_speeds_mps") == mission.leg_speeds_mps)
    return mission.items if same else None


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


def _timeline_rows(mission: Mission, origin: GeodeticOrigin | None
                   ) -> tuple[GeodeticOrigin, list[tuple[int, int, list[float | None]]]]:
    """An edited mission as items (command, frame, params): its waypoints (frame 3 about the
    origin, holds in param1), a DO_CHANGE_SPEED where the leg speed changes, a DO_JUMP for ever
    to `loop_to`. DO_JUMP's param1 is the waypoint's row (from 1)."""
    origin, lat, lon, rel_alt = _export_positions(mission, origin)
    radius = float(mission.switch_radius_m or 0)
    rows: list[tuple[int, int, list[float | None]]] = []
    row_of: list[int] = []
    speed: float | None = None
    for i, (la, lo, h) in enumerate(zip(lat, lon, rel_alt)):
        hold = mission.holds_s[i] if mission.holds_s else 0.0
        row_of.append(len(rows) + 1)
        rows.append((M.MAV_CMD_NAV_WAYPOINT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                     [hold, radius, 0.0, None, float(la), float(lo), float(h)]))
        leg = mission.leg_speeds_mps[i] if mission.leg_speeds_mps else None
        if leg != speed:
            rows.append((M.MAV_CMD_DO_CHANGE_SPEED, M.MAV_FRAME_MISSION,
                         [1.0, -2.0 if leg is None else leg, -1.0, 0.0, 0.0, 0.0, 0.0]))
            speed = leg
    if mission.loop_to is not None:
        rows.append((M.MAV_CMD_DO_JUMP, M.MAV_FRAME_MISSION,
                     [float(row_of[mission.loop_to]), -1.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
    return origin, rows


def has_timeline(mission: Mission) -> bool:
    """Whether the mission flies more than its waypoints: a leg speed, a hold or a loop."""
    return (mission.loop_to is not None or any(v is not None for v in mission.leg_speeds_mps or ())
            or any(v for v in mission.holds_s or ()))


def timeline_items(mission: Mission, origin: GeodeticOrigin) -> list[MissionItem]:
    """The mission as the MAVLink items of an upload (seq from 0, no home row), as the WPL export
    writes an edited mission (`_timeline_rows`): its waypoints in MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    with their holds in param1, a DO_CHANGE_SPEED where the leg speed changes, a DO_JUMP for ever
    to `loop_to`; a vehicle reads them back as an import does (`items_to_mission`)."""
    items = []
    for seq, (command, frame, values) in enumerate(_timeline_rows(mission, origin)[1]):
        p = [math.nan if v is None else float(v) for v in values]
        x = y = 0
        if command == M.MAV_CMD_DO_JUMP:
            p[0] -= 1.0  # the rows count from 1, after a WPL file's home row
        elif frame == M.MAV_FRAME_GLOBAL_RELATIVE_ALT:
            frame, x, y = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, round(p[4] * 1e7), round(p[5] * 1e7)
        items.append(MissionItem(seq, frame, command, x, y, p[6], *p[:4], current=int(seq == 0)))
    return items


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


def _plan_simple(path: str, raw: dict[str, Any]) -> FileItem:
    """A SimpleItem (params of 7, or QGroundControl's older 4 and a "coordinate")."""
    command = _field(raw, "command", int, path + ".")
    frame = _field(raw, "frame", int, path + ".")
    params = _field(raw, "params", list, path + ".")
    if len(params) == 4 and isinstance(raw.get("coordinate"), list) and len(raw["coordinate"]) == 3:
        params = params + raw["coordinate"]
    if len(params) != 7:
        raise MissionError(f"{path}.params: expected 7 values, got {len(params)}")
    values = [_plan_param(v, f"{path}.params[{i}]") for i, v in enumerate(params)]
    auto_continue = raw.get("autoContinue", True)
    if not isinstance(auto_continue, bool):
        raise MissionError(f"{path}.autoContinue: must be true or false, got "
                           f"{describe_value(auto_continue)}")
    jump_id = raw.get("doJumpId")
    if jump_id is not None and (isinstance(jump_id, bool) or not isinstance(jump_id, int)):
        raise MissionError(f"{path}.doJumpId: must be an integer, got {describe_value(jump_id)}")
    return FileItem(path, command, frame, tuple(values[:4]), *values[4:], auto_continue, jump_id)


def _plan_entries(items: list[Any]) -> tuple[list[FileItem], dict[int, tuple[str, dict]], list[str]]:
    """The plan's simple items (a ComplexItem's inner ones in its place), its ComplexItems by
    the index of their first inner item, and the items that cannot be flown."""
    flat: list[FileItem] = []
    containers: dict[int, tuple[str, dict]] = {}
    reasons: list[str] = []
    for index, raw in enumerate(items):
        path = f"mission.items[{index}]"
        if not isinstance(raw, dict):
            raise MissionError(f"{path}: must be an object, got {describe_value(raw)}")
        kind = raw.get("type")
        if kind == "SimpleItem":
            flat.append(_plan_simple(path, raw))
            continue
        if kind != "ComplexItem":
            reasons.append(f"{path}: item type {describe_value(kind)}")
            continue
        inner = (raw.get("TransectStyleComplexItem") or {}).get("Items")
        if not isinstance(inner, list) or not inner:
            reasons.append(f"{path}: ComplexItem {raw.get('complexItemType', '?')!r} without inner "
                           "Items (a survey or corridor scan carries them)")
            continue
        containers[len(flat)] = (path, raw)
        for j, sub in enumerate(inner):
            sub_path = f"{path}.TransectStyleComplexItem.Items[{j}]"
            if not isinstance(sub, dict) or sub.get("type", "SimpleItem") != "SimpleItem":
                raise MissionError(f"{sub_path}: must be a SimpleItem object")
            flat.append(_plan_simple(sub_path, sub))
    return flat, containers, reasons


def _with_containers(records: list[dict[str, Any]], containers: dict[int, tuple[str, dict]],
                     ) -> list[dict[str, Any]]:
    """The records with each ComplexItem's own before its inner items (marked inner)."""
    out: list[dict[str, Any]] = []
    ends = {}
    for start, (path, raw) in containers.items():
        count = len(raw["TransectStyleComplexItem"]["Items"])
        ends.update(dict.fromkeys(range(start, start + count), start))
    for k, record in enumerate(records):
        if k in containers:
            path, raw = containers[k]
            inner = records[k:k + len(raw["TransectStyleComplexItem"]["Items"])]
            made = sorted({w for r in inner for w in r["waypoints"]})
            out.append({"label": path, "command": None,
                        "name": f"ComplexItem {raw.get('complexItemType', '?')}",
                        "became": f"its {len(inner)} inner items, below"
                                  + (f": waypoints {made[0]}-{made[-1]}" if made else ""),
                        "flown": any(r["flown"] for r in inner), "waypoints": made,
                        "complex_item": raw})
        out.append({**record, "inner": k in ends})
    return out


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
    if len(items) > MAX_FILE_ITEMS:
        raise MissionError(f"mission.items: {len(items)} items, at most {MAX_FILE_ITEMS} allowed")
    fence = _field(plan, "geoFence", dict, "") if "geoFence" in plan else {}
    rally = _field(plan, "rallyPoints", dict, "") if "rallyPoints" in plan else {}
    home = mission.get("plannedHomePosition")
    if home is not None:
        if not isinstance(home, list) or len(home) != 3:
            raise MissionError("mission.plannedHomePosition: expected [lat, lon, alt], got "
                               f"{describe_value(home)}")
        home = _origin_from("mission.plannedHomePosition", *home)
    origin = origin or home
    if origin is None:
        raise MissionError("origin: the file has no home position; give the geodetic origin "
                           "(the GPS base antenna position)")
    flat, containers, reasons = _plan_entries(items)
    geofence = None
    if fence.get("polygons") or fence.get("circles"):
        try:
            geofence = geofence_from_plan(fence, origin)
        except GeofenceError as exc:
            reasons.append(str(exc))
    fields, item_reasons = convert_items(flat, origin, home, max_waypoints)
    refuse_unflyable(reasons + item_reasons, "mission.items")
    check_two_waypoints(fields, "mission.items")
    records = _with_containers(fields.pop("items"), containers)
    if geofence is not None:
        records.append({"label": "geoFence", "command": None, "name": "geofence", "flown": True,
                        "became": f"kept and enforced: {len(geofence.polygons)} polygon(s), "
                                  f"{len(geofence.circles)} circle(s)"})
    if rally.get("points"):
        records.append({"label": "rallyPoints", "command": None, "name": "rally points",
                        "flown": False, "became": f"ignored: {len(rally['points'])} rally "
                        "point(s) (the airship has no rally-point failsafe)"})
    return parse_mission({"name": name, "origin": origin.model_dump(),
                          "home": None if home is None else home.model_dump(),
                          "geofence": None if geofence is None else geofence.model_dump(),
                          **fields, "items": records, **_own_plan_settings(plan, mission)},
                         max_waypoints)


def _own_plan_settings(plan: dict[str, Any], mission: dict[str, Any]) -> dict[str, Any]:
    """The guidance law and speed of a plan this ground station wrote (another ground
    station's cruiseSpeed is its vehicle's, not the airship's)."""
    if plan.get("groundStation") != PLAN_GROUND_STATION:
        return {}
    return {"guidance": plan.get("guidance", "dynamic"), "u_d_mps": mission.get("cruiseSpeed")}


def _plan_item(command: int, frame: int, params: list[float | None], auto_continue: bool,
               jump_id: int) -> dict[str, Any]:
    item: dict[str, Any] = {"autoContinue": auto_continue, "command": command, "doJumpId": jump_id,
                            "frame": frame, "params": params, "type": "SimpleItem"}
    if frame in PLAN_ALTITUDE_MODES:
        item.update(AMSLAltAboveTerrain=None, Altitude=params[6],
                    AltitudeMode=PLAN_ALTITUDE_MODES[frame])
    return item


def mission_to_plan(mission: Mission, origin: GeodeticOrigin | None = None) -> str:
    """A QGroundControl .plan (vehicleType 7, airship): the file's items as they came when the
    mission still flies them, else its waypoints (frame 3 about the origin, the origin as planned
    home) with its holds, speeds and loop."""
    records = _unchanged_items(mission)
    if records is not None:
        origin = mission.origin
        home = mission.home or origin
        items = [r.complex_item if r.complex_item is not None else
                 _plan_item(r.command, r.frame, r.params, r.auto_continue,
                            r.jump_id if r.jump_id is not None else k + 1)
                 for k, r in enumerate(records)
                 if not r.inner and (r.command is not None or r.complex_item is not None)]
    else:
        origin, rows = _timeline_rows(mission, origin)
        home = origin
        items = [_plan_item(cmd, frame, params, True, k + 1)
                 for k, (cmd, frame, params) in enumerate(rows)]
    speed = mission.u_d_mps or GuidanceConfig().u_d_mps
    fence = (geofence_to_plan(mission.geofence, origin) if mission.geofence is not None
             else {"circles": [], "polygons": [], "version": 2})
    plan = {
        "fileType": "Plan",
        "geoFence": fence,
        "groundStation": PLAN_GROUND_STATION,
        "guidance": mission.guidance,  # read back by this ground station only
        "mission": {
            "cruiseSpeed": speed,
            "firmwareType": mavlink.MAV_AUTOPILOT_GENERIC,
            "globalPlanAltitudeMode": 1,
            "hoverSpeed": speed,
            "items": items,
            "plannedHomePosition": [home.lat_deg, home.lon_deg, home.alt_m],
            "vehicleType": mavlink.MAV_TYPE_AIRSHIP,
            "version": 2,
        },
        "rallyPoints": {"points": [], "version": 2},
        "version": 1,
    }
    return json.dumps(plan, indent=4, sort_keys=True) + "\n"


# --- QGC WPL 110 -------------------------------------------------------------------------

_WPL_FIELDS = ("index", "current", "frame", "command", "param1", "param2", "param3", "param4",
               "latitude", "longitude", "altitude", "autocontinue")


def _wpl_line(number: int, line: str) -> tuple[int, FileItem]:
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
    return seq, FileItem(f"line {number} (item {seq})", command, frame, tuple(values[4:8]),
                         *values[8:11], auto_continue=bool(values[11]), jump_id=seq)


def wpl_to_mission(text: str | bytes, name: str = "QGC WPL mission",
                   origin: GeodeticOrigin | None = None,
                   max_waypoints: int = MAX_WAYPOINTS) -> Mission:
    """A `QGC WPL 110` file as a Mission. Item 0 is the home position (as Mission Planner
    and QGroundControl write it): the default origin and the reference of relative altitudes;
    items 1.. are the mission. LF or CRLF line endings."""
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
    if len(numbered) - 1 > MAX_FILE_ITEMS:
        raise MissionError(f"items: {len(numbered) - 1} items after the home position, "
                           f"at most {MAX_FILE_ITEMS} allowed")
    items: list[FileItem] = []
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
                           f"{enum_name('MAV_FRAME', mavlink.MAV_FRAME_GLOBAL)}, got frame "
                           f"{home_item.frame}")
    home = _origin_from(home_item.label, home_item.lat, home_item.lon, home_item.alt)
    return items_to_mission(items[1:], origin or home, name, "items", home, max_waypoints)


def _is_item(line: str) -> bool:
    stripped = line.strip()
    return bool(stripped) and not stripped.startswith("#")


def _wpl_row(seq: int, frame: int, command: int, params: Sequence[float | None],
             auto_continue: bool = True, current: int = 0) -> str:
    p = [math.nan if v is None else float(v) for v in params]
    return (f"{seq}\t{current}\t{frame}\t{command}\t" + "\t".join(f"{v:.8f}" for v in p[:4])
            + f"\t{p[4]:.10f}\t{p[5]:.10f}\t{p[6]:.6f}\t{int(auto_continue)}")


def mission_to_wpl(mission: Mission, origin: GeodeticOrigin | None = None) -> str:
    """A `QGC WPL 110` file: item 0 the home (frame 0), then the file's items as they came when
    the mission still flies them (a ComplexItem's inner items in its place, DO_JUMP targets
    renumbered), else its waypoints (frame 3 above the origin) with holds, speeds and loop.
    Latitudes/longitudes to 1e-10 degree (0.01 mm)."""
    records = _unchanged_items(mission)
    if records is not None:
        home = mission.home or mission.origin
        simple = [r for r in records if r.command is not None]
        seq_of = {r.jump_id: k for k, r in enumerate(simple, start=1) if r.jump_id is not None}
        rows = []
        for k, r in enumerate(simple, start=1):
            params = list(r.params or [0.0] * 7)
            if r.command == M.MAV_CMD_DO_JUMP and params[0] is not None:
                params[0] = float(seq_of[int(params[0])])
            rows.append(_wpl_row(k, r.frame or 0, r.command, params, r.auto_continue))
    else:
        home, timeline = _timeline_rows(mission, origin)
        rows = [_wpl_row(k, frame, cmd, params) for k, (cmd, frame, params) in enumerate(timeline, start=1)]
    home_row = _wpl_row(0, M.MAV_FRAME_GLOBAL, M.MAV_CMD_NAV_WAYPOINT,
                        [0, 0, 0, 0, home.lat_deg, home.lon_deg, home.alt_m], current=1)
    return "\n".join([WPL_HEADER, home_row, *rows]) + "\n"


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
