"""Mission items (of a .plan or WPL file, or a MAVLink upload) as what an airship can fly:
`convert_items` walks them as a vehicle runs them and gives the Mission fields they make
(waypoints in local NED metres about the origin, leg speeds, holds, a loop, the switch radius)
with a record of each item (`MissionItemRecord`: as it came, and what it became).

- NAV_WAYPOINT and SPLINE_WAYPOINT: a waypoint (a spline is flown straight); param1, a
  waypoint's hold time, becomes its hold.
- TAKEOFF: a climb to its altitude at its position (latitude/longitude 0: the position before
  it, or home). LAND: a waypoint on the ground (D = 0) at its position. RETURN_TO_LAUNCH: a
  waypoint at home (the file's home, else the origin) at the altitude of the waypoint before.
- LOITER_TIME: a waypoint held for param1 seconds; LOITER_UNLIM, LOITER_TURNS, LOITER_TO_ALT:
  a waypoint (the airship hovers rather than circles); NAV_DELAY: a hold at the waypoint before.
- DO_CHANGE_SPEED (ground or air speed): the speed of the legs after it (-2: the mission's),
  at most the guidance' limit.
- DO_JUMP: its repeats unrolled; a count of -1 (for ever) is `loop_to`, flown until the
  operator changes mode, and the items after it are never reached.
- Items that do not move the airship (ROI, camera, gimbal, other DO_* and CONDITION_*): kept,
  not flown.
- Terrain frames (10, 11) take the altitude above home (no terrain data here), a null altitude
  the altitude of the waypoint before (else after) it; a point that coincides with the one
  before merges into it. Each is noted in the record.
Unflyable, all reported together: an unknown command or another navigation command, a position
in a frame that has no meaning here (local or mission frames), a waypoint below the ground, a
DO_JUMP to no item or forwards.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Annotated, Any

import pymap3d
from pydantic import Field

from control.guidance import GuidanceConfig
from telemetry.documents import MAX_WAYPOINTS, StrictModel, describe_value, fixed_list, upper_bound
from telemetry.mavlink.dialect import mavlink

M = mavlink
ORIGIN_ALT_RANGE_M = (-1000.0, 10000.0)  # the geodetic origin's altitude (AMSL)
MAX_LISTED = 10
"""Unflyable items named in one error message; the rest are counted."""
GROUND_TOLERANCE_M = 0.001
"""A point this little below the ground (a file's rounding) is on it."""
SAME_POINT_M = 0.01
"""A navigation item this close to the waypoint before it merges into that waypoint."""
MAX_SPEED_MPS = upper_bound(GuidanceConfig, "u_d_mps")

ABSOLUTE_FRAMES = (M.MAV_FRAME_GLOBAL, M.MAV_FRAME_GLOBAL_INT)
RELATIVE_FRAMES = (M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
TERRAIN_FRAMES = (M.MAV_FRAME_GLOBAL_TERRAIN_ALT, M.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT)
POSITION_FRAMES = ABSOLUTE_FRAMES + RELATIVE_FRAMES + TERRAIN_FRAMES

POINT_COMMANDS = {
    M.MAV_CMD_NAV_WAYPOINT: "waypoint",  # these four are said with their numbers (_fly_point)
    M.MAV_CMD_NAV_SPLINE_WAYPOINT: "waypoint, flown straight (the guidance flies no splines)",
    M.MAV_CMD_NAV_TAKEOFF: "climb",
    M.MAV_CMD_NAV_LAND: "descent to the ground (D = 0)",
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
    params: fixed_list(float | None, 7) | None = None  # param1..4, x (lat), y (lon), z (alt); null as null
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


def enum_name(enum: str, value: int) -> str:
    """A MAVLink enum value as named in messages: 'MAV_FRAME_GLOBAL (0)'."""
    entry = mavlink.enums[enum].get(value)
    return f"{entry.name} ({value})" if entry is not None else f"{enum} {value}"


def _command_name(command: int) -> str:
    entry = mavlink.enums["MAV_CMD"].get(command)
    return entry.name if entry is not None else f"MAV_CMD {command}"


def check_position(label: str, lat: float, lon: float, alt: float) -> None:
    """MissionError naming `label` unless latitude and longitude are degrees and alt finite."""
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
        return f"{enum_name('MAV_CMD', cmd)}: a navigation command the airship cannot fly"
    if cmd in POINT_COMMANDS:
        if item.frame not in POSITION_FRAMES:
            return (f"{name} in frame {enum_name('MAV_FRAME', item.frame)}: a position frame "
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
            self.note(k, f"frame {enum_name('MAV_FRAME', item.frame)}: the altitude above "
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
    if cmd == M.MAV_CMD_NAV_LOITER_TIME:
        became = f"hold {hold:g} s at waypoint {index}"
    elif cmd == M.MAV_CMD_NAV_WAYPOINT:
        became = f"waypoint {index}" + (f", hold {hold:g} s" if hold else "")
    elif cmd == M.MAV_CMD_NAV_TAKEOFF:
        became = f"climb to {-point[2]:.1f} m: waypoint {index}"
    else:
        became = f"{POINT_COMMANDS[cmd]}: waypoint {index}"
    conv.became.setdefault(k, became)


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


def check_two_waypoints(fields: dict[str, Any], where: str) -> None:
    if len(fields["waypoints"]) < 2:
        raise MissionError(f"{where}: expected at least 2 waypoints, got {len(fields['waypoints'])}")


def refuse_unflyable(reasons: list[str], where: str) -> None:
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
            check_position(item.label, item.lat, item.lon, 0.0 if math.isnan(item.alt) else item.alt)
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
