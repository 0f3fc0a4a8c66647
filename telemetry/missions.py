"""Missions: the project's own JSON format, QGroundControl `.plan` files and `QGC WPL 110`
waypoint files.

A `Mission` holds waypoints in local NED metres about the geodetic origin (the GPS base
antenna), at or above the ground (D <= 0), the guidance settings, and the timeline the
waypoints alone cannot say: per-waypoint leg speeds and holds, a loop, a geofence. A mission read
from a file keeps the file's items as they came with what the import made of each (`items`,
the conversion report), so that an export writes them back. Latitude/longitude are converted
with pymap3d (geodetic2ned / ned2geodetic, WGS-84) about the origin; a round trip NED -> file
-> NED keeps every waypoint to well under 1 cm.

Conversion of the items (`items_to_mission`), for an airship that hovers and flies waylines:
- NAV_WAYPOINT and SPLINE_WAYPOINT: a waypoint (a spline is flown straight); param1, a
  waypoint's hold time, becomes its hold.
- TAKEOFF: a climb to its altitude at its position (latitude/longitude 0: the position before
  it, or home). LAND: a waypoint on the ground (D = 0) at its position. RETURN_TO_LAUNCH: a
  waypoint at home (the file's home, else the origin) at the altitude of the waypoint before.
- LOITER_TIME: a waypoint held for param1 seconds; LOITER_UNLIM, LOITER_TURNS, LOITER_TO_ALT:
  a waypoint (the airship hovers rather than circles); NAV_DELAY: a hold at the waypoint before.
- DO_CHANGE_SPEED (ground or air speed): the speed of the legs after it (-2: the mission's).
- DO_JUMP: its repeats unrolled; a count of -1 (for ever) is `loop_to`, flown until the
  operator changes mode, and the items after it are never reached.
- A plan's ComplexItem (survey, corridor scan): its inner items, in place.
- Items that do not move the airship (ROI, camera, gimbal, other DO_* and CONDITION_*): kept,
  not flown.
- Terrain frames (10, 11) take the altitude above home (no terrain data here), a null altitude
  the altitude of the waypoint before (else after) it; a point that coincides with the one
  before merges into it. Each is noted in the report.
Refused, all in one `MissionError`: an unknown command or another navigation command, a
position in a frame that has no meaning here (local or mission frames), a waypoint below the
ground, a DO_JUMP to no item or forwards, a plan's geofence that cannot be read. A plan's
rally points are ignored (the airship has no rally failsafe) and said so in the report.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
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
    StrictModel,
    Waypoints,
    describe_validation_error,
    describe_value,
    loads_json,
    rule_error,
    upper_bound,
)
from telemetry.geofence import Geofence, GeofenceError, geofence_from_plan, geofence_to_plan
from telemetry.mavlink.dialect import mavlink

M = mavlink
WPL_HEADER = "QGC WPL 110"
PLAN_GROUND_STATION = "airship-gs"
ORIGIN_ALT_RANGE_M = (-1000.0, 10000.0)  # the geodetic origin's altitude (AMSL)
MAX_LISTED = 10
"""Unflyable items named in one error message; the rest are counted."""
MAX_FILE_ITEMS = 10 * MAX_WAYPOINTS
"""A file's items, at most (a survey's camera items outnumber its waypoints)."""
GROUND_TOLERANCE_M = 0.001
"""A point this little below the ground (a file's rounding) is on it."""
SAME_POINT_M = 0.01
"""A navigation item this close to the waypoint before it merges into that waypoint."""
MAX_SPEED_MPS = upper_bound(GuidanceConfig, "u_d_mps")

ABSOLUTE_FRAMES = (M.MAV_FRAME_GLOBAL, M.MAV_FRAME_GLOBAL_INT)
RELATIVE_FRAMES = (M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
TERRAIN_FRAMES = (M.MAV_FRAME_GLOBAL_TERRAIN_ALT, M.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT)
POSITION_FRAMES = ABSOLUTE_FRAMES + RELATIVE_FRAMES + TERRAIN_FRAMES
PLAN_ALTITUDE_MODES = {**dict.fromkeys(RELATIVE_FRAMES, 1), **dict.fromkeys(ABSOLUTE_FRAMES, 2),
                       **dict.fromkeys(TERRAIN_FRAMES, 4)}
"""QGroundControl's AltitudeMode of a frame (relative 1, absolute 2, terrain frame 4)."""

POINT_COMMANDS = {
    M.MAV_CMD_NAV_WAYPOINT: "waypoint",
    M.MAV_CMD_NAV_SPLINE_WAYPOINT: "waypoint, flown straight (the guidance flies no splines)",
    M.MAV_CMD_NAV_TAKEOFF: "climb",
    M.MAV_CMD_NAV_LAND: "descent to the ground",
    M.MAV_CMD_NAV_LOITER_TIME: "hold",
    M.MAV_CMD_NAV_LOITER_UNLIM: "waypoint (the airship hovers rather than circles)",
    M.MAV_CMD_NAV_LOITER_TURNS: "waypoint (the airship hovers rather than circles)",
    M.MAV_CMD_NAV_LOITER_TO_ALT: "waypoint at its altitude (the airship hovers rather than circles)",
}
"""Navigation commands that fly to a position, and what they become."""
NOT_FLOWN_NAV = (M.MAV_CMD_NAV_ROI,)
"""Navigation commands that do not move the airship."""


class MissionError(ValueError):
    """A mission that cannot be used; str() is one line naming the field or the items."""


class GeodeticOrigin(StrictModel):
    """The origin of the local NED frame: WGS-84 latitude/longitude in degrees and altitude
    in metres, in the same datum as the files' altitudes (QGroundControl: AMSL)."""

    lat_deg: Annotated[float, Field(ge=-90, le=90)]
    lon_deg: Annotated[float, Field(ge=-180, le=180)]
    alt_m: Annotated[float, Field(ge=ORIGIN_ALT_RANGE_M[0], le=ORIGIN_ALT_RANGE_M[1])]


class MissionItemRecord(StrictModel):
    """One item of the file a mission came from, as it came, and what the import made of it."""

    label: str  # where it is in the file
    name: str  # the command's name, or "ComplexItem <type>"
    command: int | None = None  # None: a plan's ComplexItem (its inner items follow it)
    frame: int | None = None
    params: list[float | None] | None = None  # param1..4, x (lat), y (lon), z (alt); null as null
    auto_continue: bool = True
    jump_id: int | None = None  # the number DO_JUMP names it by (plan doJumpId, WPL seq)
    became: str  # what it became
    flown: bool
    waypoints: list[int] = []  # the mission's waypoints it became
    notes: list[str] = []
    complex_item: dict[str, Any] | None = None  # a plan's ComplexItem as it came
    inner: bool = False  # inside the ComplexItem before it

    def file_item(self) -> FileItem:
        """The item as the conversion reads it."""
        p = [math.nan if v is None else v for v in (self.params or [0.0] * 7)]
        return FileItem(self.label, self.command or 0, self.frame or 0, tuple(p[:4]), p[4], p[5],
                        p[6], self.auto_continue, self.jump_id)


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


# --- items of the geodetic formats -------------------------------------------------------

@dataclass(frozen=True)
class FileItem:
    """One mission item of a .plan or WPL file or of a MAVLink upload."""

    label: str  # where it is in the file, for messages and the report
    command: int
    frame: int
    params: tuple[float, float, float, float]  # param1..4, NaN for null
    lat: float  # x, degrees
    lon: float  # y, degrees
    alt: float  # z, metres in `frame`; NaN for null
    auto_continue: bool = True
    jump_id: int | None = None  # the number DO_JUMP names it by (plan doJumpId, WPL/MAVLink seq)


def _enum_name(enum: str, value: int) -> str:
    entry = mavlink.enums[enum].get(value)
    return f"{entry.name} ({value})" if entry is not None else f"{enum} {value}"


def _command_name(command: int) -> str:
    entry = mavlink.enums["MAV_CMD"].get(command)
    return entry.name if entry is not None else f"MAV_CMD {command}"


def _check_position(label: str, lat: float, lon: float, alt: float) -> None:
    for name, value, bound in (("latitude", lat, 90), ("longitude", lon, 180)):
        if not math.isfinite(value) or abs(value) > bound:
            raise MissionError(f"{label}: {name} must be within [-{bound}, {bound}] degrees, "
                               f"got {describe_value(value)}")
    if not math.isfinite(alt):
        raise MissionError(f"{label}: altitude must be a finite number, got "
                           f"{describe_value(alt)}")


def _why_unflyable(item: FileItem) -> str | None:
    """Why the airship cannot fly `item`, or None."""
    cmd = item.command
    if cmd not in mavlink.enums["MAV_CMD"]:
        return f"unknown command {cmd}"
    name = _command_name(cmd)
    if name.startswith("MAV_CMD_NAV_") and cmd not in POINT_COMMANDS and cmd not in NOT_FLOWN_NAV \
            and cmd not in (M.MAV_CMD_NAV_RETURN_TO_LAUNCH, M.MAV_CMD_NAV_DELAY):
        return f"{_enum_name('MAV_CMD', cmd)}: a navigation command the airship cannot fly"
    if cmd in POINT_COMMANDS:
        if item.frame not in POSITION_FRAMES:
            return (f"{name} in frame {_enum_name('MAV_FRAME', item.frame)}: a position frame "
                    "that has no meaning here (global, relative or terrain frames only)")
    if cmd == M.MAV_CMD_DO_JUMP and not (math.isfinite(item.params[0]) and math.isfinite(item.params[1])
                                         and item.params[1] >= -1):
        return "DO_JUMP needs a target (param1) and a repeat count (param2) >= -1"
    return None


@dataclass
class _Conversion:
    """The state of the walk through the items (in the order the vehicle would run them)."""

    items: Sequence[FileItem]
    origin: GeodeticOrigin
    home: GeodeticOrigin
    max_waypoints: int
    points: list[list[float]] = field(default_factory=list)
    speeds: list[float | None] = field(default_factory=list)
    holds: list[float] = field(default_factory=list)
    radii: list[float | None] = field(default_factory=list)
    speed: float | None = None
    loop_to: int | None = None
    made: dict[int, list[int]] = field(default_factory=dict)  # item index -> waypoints
    became: dict[int, str] = field(default_factory=dict)
    notes: dict[int, list[str]] = field(default_factory=dict)
    flown: set[int] = field(default_factory=set)  # items that changed what is flown
    reasons: list[str] = field(default_factory=list)  # why items cannot be flown

    def note(self, k: int, text: str) -> None:
        if text not in self.notes.setdefault(k, []):
            self.notes[k].append(text)

    def ned(self, item: FileItem, alt: float) -> list[float]:
        """The item's point in NED about the origin, its altitude `alt` read in its frame."""
        amsl = alt + (0.0 if item.frame in ABSOLUTE_FRAMES else self.home.alt_m)
        if item.lat == 0 and item.lon == 0:  # "here": the point before (or home)
            before = self.points[-1] if self.points else self.home_ned()
            return [before[0], before[1], self.origin.alt_m - amsl]
        n, e, d = pymap3d.geodetic2ned(item.lat, item.lon, amsl, self.origin.lat_deg,
                                       self.origin.lon_deg, self.origin.alt_m)
        return [float(n), float(e), float(d)]

    def home_ned(self) -> list[float]:
        n, e, d = pymap3d.geodetic2ned(self.home.lat_deg, self.home.lon_deg, self.home.alt_m,
                                       self.origin.lat_deg, self.origin.lon_deg, self.origin.alt_m)
        return [float(n), float(e), float(d)]

    def add(self, k: int, point: list[float], hold: float = 0.0, radius: float | None = None) -> int:
        """A waypoint made by item k (merged into the one before when at its point)."""
        if self.points and math.dist(self.points[-1], point) < SAME_POINT_M:
            self.holds[-1] += hold
            self.note(k, "at the point of the waypoint before: merged into it")
        else:
            if len(self.points) >= self.max_waypoints:
                raise MissionError(f"waypoints: more than {self.max_waypoints} (DO_JUMP repeats "
                                   f"unrolled), at most {self.max_waypoints} allowed")
            self.points.append(point)
            self.speeds.append(self.speed)
            self.holds.append(hold)
            self.radii.append(radius)
        index = len(self.points) - 1
        if index not in self.made.setdefault(k, []):
            self.made[k].append(index)
        return index

    def altitude(self, k: int) -> float:
        """Item k's altitude in its frame; a null one from its neighbours (noted)."""
        item = self.items[k]
        if item.frame in TERRAIN_FRAMES:
            self.note(k, f"frame {_enum_name('MAV_FRAME', item.frame)}: the altitude above "
                      "terrain is taken above home (no terrain data)")
        if not math.isnan(item.alt):
            return item.alt
        if self.points:
            self.note(k, "null altitude: the altitude of the waypoint before")
            amsl = self.origin.alt_m - self.points[-1][2]
            return amsl if item.frame in ABSOLUTE_FRAMES else amsl - self.home.alt_m
        for later in self.items[k + 1:]:
            if later.command in POINT_COMMANDS and not math.isnan(later.alt) \
                    and later.frame == item.frame:
                self.note(k, "null altitude: the altitude of the waypoint after")
                return later.alt
        raise MissionError(f"{item.label}: null altitude and no waypoint in the same frame to take "
                           "one from")


def _below_ground(conv: _Conversion, k: int, point: list[float]) -> None:
    if point[2] <= GROUND_TOLERANCE_M:
        point[2] = min(point[2], 0.0)
    else:
        conv.reasons.append(f"{conv.items[k].label}: the waypoint is {point[2]:.2f} m below the "
                            "origin (D > 0); waypoints must be at or above the ground")
        point[2] = 0.0


def _fly_point(conv: _Conversion, k: int) -> None:
    item = conv.items[k]
    cmd, p1 = item.command, item.params[0]
    point = conv.ned(item, conv.altitude(k) if cmd != M.MAV_CMD_NAV_LAND else 0.0)
    if cmd == M.MAV_CMD_NAV_LAND:
        point[2] = 0.0
    _below_ground(conv, k, point)
    hold = 0.0
    if cmd in (M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_NAV_LOITER_TIME) and math.isfinite(p1) and p1 > 0:
        hold = p1
    radius = item.params[1] if cmd == M.MAV_CMD_NAV_WAYPOINT and item.params[1] > 0 else None
    index = conv.add(k, point, hold, radius)
    if not item.auto_continue:
        conv.note(k, "autoContinue false: flown on (the airship does not wait for the operator)")
    what = POINT_COMMANDS[cmd]
    if cmd == M.MAV_CMD_NAV_LOITER_TIME:
        what, hold = f"hold {hold:g} s at", 0.0
    elif cmd == M.MAV_CMD_NAV_TAKEOFF:
        what = f"climb to {-point[2]:.1f} m"
    elif cmd == M.MAV_CMD_NAV_LAND:
        what = "descent to the ground (D = 0)"
    conv.became.setdefault(k, f"{what}: waypoint {index}" + (f", hold {hold:g} s" if hold else ""))


def _fly_home(conv: _Conversion, k: int) -> None:
    home = conv.home_ned()
    d = conv.points[-1][2] if conv.points else home[2]
    index = conv.add(k, [home[0], home[1], d])
    conv.became.setdefault(k, f"leg home at {-d:.1f} m: waypoint {index}")


def _hold_here(conv: _Conversion, k: int) -> None:
    seconds = conv.items[k].params[0]
    if not conv.points or not (math.isfinite(seconds) and seconds >= 0):
        conv.became.setdefault(k, "kept, not flown")
        conv.note(k, "a delay until a time of day, or before any waypoint: not honoured")
        return
    conv.holds[-1] += seconds
    conv.flown.add(k)
    conv.made.setdefault(k, [])
    if len(conv.points) - 1 not in conv.made[k]:
        conv.made[k].append(len(conv.points) - 1)
    conv.became.setdefault(k, f"hold {seconds:g} s at waypoint {len(conv.points) - 1}")


def _change_speed(conv: _Conversion, k: int) -> None:
    kind, speed = conv.items[k].params[:2]
    if kind not in (0, 1) or not math.isfinite(speed) or speed == -1 or speed == 0:
        conv.became.setdefault(k, "kept, not flown")
        conv.note(k, "a climb or descent speed, or no change: not honoured")
        return
    if speed == -2 or speed < 0:
        conv.speed = None
    elif speed > MAX_SPEED_MPS:
        conv.speed = MAX_SPEED_MPS
        conv.note(k, f"{speed:g} m/s limited to {MAX_SPEED_MPS:g} m/s (the guidance' limit)")
    else:
        conv.speed = speed
    if conv.points:
        conv.speeds[-1] = conv.speed
    conv.flown.add(k)
    after = f"after waypoint {len(conv.points) - 1}" if conv.points else "from the first waypoint"
    said = "the mission's speed" if conv.speed is None else f"{conv.speed:g} m/s"
    conv.became.setdefault(k, f"{said} for the legs {after}")


def _jump(conv: _Conversion, k: int, target: int, counters: dict[int, int]) -> int | None:
    """The item to run after DO_JUMP k (None: a loop for ever, the walk ends)."""
    count = int(conv.items[k].params[1])
    conv.flown.add(k)
    first = min((w for j in range(target, k) for w in conv.made.get(j, [])[-1:]), default=None)
    if count < 0:
        if first is None or first >= len(conv.points) - 1:
            raise MissionError(f"{conv.items[k].label}: DO_JUMP for ever to a loop of fewer than "
                               "two waypoints")
        conv.loop_to = first
        conv.became[k] = (f"loop back to waypoint {first} for ever (flown until the operator "
                          "changes mode)")
        return None
    remaining = counters.setdefault(k, count)
    conv.became.setdefault(k, f"repeat from {conv.items[target].label} {count} more time(s), "
                           "unrolled")
    if remaining > 0:
        counters[k] = remaining - 1
        return target
    return k + 1


def _walk(conv: _Conversion) -> None:
    """Run the items as the vehicle would: waypoints, holds, speeds, jumps unrolled."""
    items = conv.items
    targets = {item.jump_id: k for k, item in enumerate(items) if item.jump_id is not None}
    counters: dict[int, int] = {}
    k = 0
    while k < len(items):
        cmd = items[k].command
        if cmd in POINT_COMMANDS:
            _fly_point(conv, k)
        elif cmd == M.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            _fly_home(conv, k)
        elif cmd == M.MAV_CMD_NAV_DELAY:
            _hold_here(conv, k)
        elif cmd == M.MAV_CMD_DO_CHANGE_SPEED:
            _change_speed(conv, k)
        elif cmd == M.MAV_CMD_DO_JUMP:
            after = _jump(conv, k, targets[int(items[k].params[0])], counters)
            if after is None:
                return
            k = after
            continue
        else:
            conv.became.setdefault(k, "kept, not flown")
        k += 1


def _jump_reasons(items: Sequence[FileItem]) -> list[str]:
    targets = {item.jump_id: k for k, item in enumerate(items) if item.jump_id is not None}
    reasons = []
    for k, item in enumerate(items):
        if item.command != M.MAV_CMD_DO_JUMP or not math.isfinite(item.params[0]):
            continue
        target = targets.get(int(item.params[0]))
        if target is None:
            reasons.append(f"{item.label}: DO_JUMP to item {item.params[0]:g}, which the mission "
                           "does not have")
        elif target >= k:
            reasons.append(f"{item.label}: DO_JUMP forwards (to {items[target].label}): only "
                           "jumps back are flown")
    return reasons


def _two_waypoints(fields: dict[str, Any], where: str) -> None:
    if len(fields["waypoints"]) < 2:
        raise MissionError(f"{where}: expected at least 2 waypoints, got {len(fields['waypoints'])}")


def _refuse(reasons: list[str], where: str) -> None:
    if reasons:
        listed = "; ".join(reasons[:MAX_LISTED])
        more = f"; and {len(reasons) - MAX_LISTED} more" if len(reasons) > MAX_LISTED else ""
        raise MissionError(f"{where}: {len(reasons)} item(s) the airship cannot fly: {listed}{more}")


def _switch_radius(conv: _Conversion) -> float | None:
    """The smallest acceptance radius (param 2) the waypoints give, noted where they differ."""
    radii = {r for r in conv.radii if r is not None}
    if len(radii) > 1:
        for k, made in conv.made.items():
            if any(conv.radii[w] not in (None, min(radii)) for w in made):
                conv.note(k, f"acceptance radius differs: the mission switches at the smallest, "
                          f"{min(radii):g} m")
    return min(radii) if radii else None


def _records(conv: _Conversion) -> list[MissionItemRecord]:
    out = []
    for k, item in enumerate(conv.items):
        flown = bool(conv.made.get(k)) or k in conv.flown
        became = conv.became.get(k, "kept, not flown: never reached (after a DO_JUMP for ever)")
        if len(conv.made.get(k, [])) > 1:
            conv.note(k, f"flown {len(conv.made[k])} times (DO_JUMP): waypoints "
                      + ", ".join(map(str, conv.made[k])))
        out.append(MissionItemRecord(
            label=item.label, command=item.command, name=_command_name(item.command),
            frame=item.frame, auto_continue=item.auto_continue, jump_id=item.jump_id,
            params=[None if math.isnan(v) else v
                    for v in (*item.params, item.lat, item.lon, item.alt)],
            became=became, flown=flown, waypoints=conv.made.get(k, []), notes=conv.notes.get(k, [])))
    return out


def convert_items(items: Sequence[FileItem], origin: GeodeticOrigin, home: GeodeticOrigin | None = None,
                  max_waypoints: int = MAX_WAYPOINTS) -> tuple[dict[str, Any], list[str]]:
    """The Mission fields the items make (waypoints, timeline, switch radius, records), and the
    reasons of every item the airship cannot fly (empty: the fields are complete)."""
    for item in items:
        if item.command in POINT_COMMANDS:
            _check_position(item.label, item.lat, item.lon, 0.0 if math.isnan(item.alt) else item.alt)
    reasons = [f"{item.label}: {why}" for item in items if (why := _why_unflyable(item)) is not None]
    reasons += _jump_reasons(items)
    if reasons:
        return {}, reasons
    conv = _Conversion(items, origin, home or origin, max_waypoints)
    _walk(conv)
    if conv.reasons:
        return {}, conv.reasons
    timeline: dict[str, Any] = {"waypoints": conv.points}
    if any(s is not None for s in conv.speeds):
        timeline["leg_speeds_mps"] = conv.speeds
    if any(conv.holds):
        timeline["holds_s"] = conv.holds
    return {**timeline, "loop_to": conv.loop_to, "switch_radius_m": _switch_radius(conv),
            "items": [r.model_dump() for r in _records(conv)]}, []


def items_to_mission(items: Sequence[FileItem], origin: GeodeticOrigin, name: str,
                     where: str = "items", home: GeodeticOrigin | None = None,
                     max_waypoints: int = MAX_WAYPOINTS) -> Mission:
    """Mission items (a file's, a MAVLink upload's; without the home row) as a Mission in NED
    about `origin`, relative altitudes above `home` (default: the origin), with the conversion
    report in `items`. MissionError lists every item the airship cannot fly."""
    fields, reasons = convert_items(items, origin, home, max_waypoints)
    _refuse(reasons, where)
    _two_waypoints(fields, where)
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
    _check_position(label, *values)
    try:
        return GeodeticOrigin(lat_deg=values[0], lon_deg=values[1], alt_m=values[2])
    except ValidationError as exc:
        raise MissionError(f"{label}.{describe_validation_error(exc)}") from None


def _unchanged_items(mission: Mission) -> list[MissionItemRecord] | None:
    """The file's items when the mission still flies what they make (else None: it was edited)."""
    if mission.items is None or mission.origin is None:
        return None
    fields, reasons = convert_items([r.file_item() for r in mission.items if r.command is not None],
                                    mission.origin, mission.home, len(mission.waypoints) + 1)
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
    _refuse(reasons + item_reasons, "mission.items")
    _two_waypoints(fields, "mission.items")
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
                           f"{_enum_name('MAV_FRAME', mavlink.MAV_FRAME_GLOBAL)}, got frame "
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
