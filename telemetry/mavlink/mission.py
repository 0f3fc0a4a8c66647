"""The MAVLink mission protocol: waypoints <-> mission items, and the vehicle's side of it.

Waypoints are [north, east, down] in m about a geodetic origin; on the wire each is a
MAV_CMD_NAV_WAYPOINT MISSION_ITEM_INT in MAV_FRAME_GLOBAL_RELATIVE_ALT_INT (lat, lon in
1e-7 deg, height above the origin in m), the frame every GCS and autopilot understands;
MAV_FRAME_LOCAL_NED items (x, y in 1e-4 m, z down in m) are accepted too.

Geofences travel the same way with mission_type MAV_MISSION_TYPE_FENCE (items:
telemetry.geofence.fence_items): after `MissionServer.keep_fence` a vehicle keeps them in a server
of their own beside the mission; a ground station uploads and downloads them with link.py's
`upload_mission` / `download_mission` and their `mission_type`.

`MissionServer` is the vehicle's end (the SITL uses it): upload (MISSION_COUNT ->
MISSION_REQUEST_INT per item -> MISSION_ITEM_INT -> MISSION_ACK) into a staging list that
replaces the active mission only when complete and valid; download (MISSION_REQUEST_LIST ->
MISSION_COUNT -> MISSION_REQUEST_INT -> MISSION_ITEM_INT -> MISSION_ACK); MISSION_CLEAR_ALL.
A missing item is re-requested after `timeout_s`, up to `retries` times, then the upload is
cancelled and the old mission stays. The ground station's end is in link.py.

Seq 0 in MAV_FRAME_GLOBAL (or _INT) is the home position, ArduPilot's convention (MAVProxy's
`wp load` of a WPL file, Mission Planner, QGC with ArduPilot send it): accepted and kept as the
mission's item 0 (a download returns it as it came), not a waypoint to fly (`flown_items`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Callable

import pymap3d

from telemetry.mavlink.dialect import mavlink

M = mavlink
GLOBAL_FRAMES = (M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT)
LOCAL_FRAMES = (M.MAV_FRAME_LOCAL_NED,)
FLYABLE_COMMANDS = (M.MAV_CMD_NAV_WAYPOINT,)
HOME_FRAMES = (M.MAV_FRAME_GLOBAL, M.MAV_FRAME_GLOBAL_INT)  # seq 0 in these: the home position
DEFAULT_ORIGIN = (45.5048, -73.5772, 30.0)  # lat, lon [deg], alt [m]: both ends' origin when none is set
TIMEOUT_S = 1.5  # the protocol's default item timeout
RETRIES = 5


class MissionError(Exception):
    """A mission transfer failed or a mission item cannot be flown; the old mission stays."""


@dataclass(frozen=True)
class MissionItem:
    """One MISSION_ITEM_INT's content (x, y: 1e-7 deg in global frames, 1e-4 m in local ones)."""

    seq: int
    frame: int
    command: int
    x: int
    y: int
    z: float
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    current: int = 0
    autocontinue: int = 1

    def message(self, target_system: int, target_component: int,
                mission_type: int = M.MAV_MISSION_TYPE_MISSION) -> Any:
        """This item as a MISSION_ITEM_INT for the given target (a mission's, or a fence's)."""
        return M.MAVLink_mission_item_int_message(
            target_system, target_component, self.seq, self.frame, self.command, self.current,
            self.autocontinue, self.param1, self.param2, self.param3, self.param4,
            self.x, self.y, self.z, mission_type)

    @classmethod
    def from_message(cls, msg: Any) -> MissionItem:
        """From a MISSION_ITEM_INT, or a legacy MISSION_ITEM (float lat/lon or metres)."""
        x, y = msg.x, msg.y
        if msg.get_type() == "MISSION_ITEM":
            scale = 1e4 if msg.frame in LOCAL_FRAMES else 1e7
            x, y = int(round(x * scale)), int(round(y * scale))
        return cls(msg.seq, msg.frame, msg.command, x, y, msg.z, msg.param1, msg.param2,
                   msg.param3, msg.param4, msg.current, msg.autocontinue)


def waypoint_items(waypoints: list[list[float]] | list[tuple[float, float, float]],
                   origin: tuple[float, float, float],
                   acceptance_radius_m: float = 0.0) -> list[MissionItem]:
    """NED waypoints [m] about `origin` (lat_deg, lon_deg, alt_m) as global mission items."""
    lat0, lon0, alt0 = origin
    items = []
    for seq, (north, east, down) in enumerate(waypoints):
        lat, lon, _ = pymap3d.ned2geodetic(north, east, down, lat0, lon0, alt0)
        items.append(MissionItem(seq, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_WAYPOINT,
                                 int(round(lat * 1e7)), int(round(lon * 1e7)), float(-down),
                                 param2=acceptance_radius_m, current=int(seq == 0)))
    return items


def item_problem(item: MissionItem) -> int:
    """MAV_MISSION_ACCEPTED when the airship can fly this item, else the MAV_MISSION_RESULT why not."""
    if item.command not in FLYABLE_COMMANDS:
        return M.MAV_MISSION_UNSUPPORTED
    if item.frame not in GLOBAL_FRAMES + LOCAL_FRAMES:
        return M.MAV_MISSION_UNSUPPORTED_FRAME
    return M.MAV_MISSION_ACCEPTED


FENCE_COMMANDS = (M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
                  M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION)
FENCE_FRAMES = HOME_FRAMES + GLOBAL_FRAMES  # a fence item's lat/lon (its altitude is not used)


def fence_item_problem(item: MissionItem) -> int:
    """MAV_MISSION_ACCEPTED for a geofence item (mission_type FENCE: polygon vertices and circles
    in a global frame), else the MAV_MISSION_RESULT why not (rally points, fence returns: none)."""
    if item.command not in FENCE_COMMANDS:
        return M.MAV_MISSION_UNSUPPORTED
    if item.frame not in FENCE_FRAMES:
        return M.MAV_MISSION_UNSUPPORTED_FRAME
    return M.MAV_MISSION_ACCEPTED


def is_home_item(item: MissionItem) -> bool:
    """Seq 0 in an absolute global frame: the home position (ArduPilot's convention), not flown."""
    return item.seq == 0 and item.frame in HOME_FRAMES and item.command == M.MAV_CMD_NAV_WAYPOINT


def flown_items(items: list[MissionItem]) -> list[MissionItem]:
    """A mission's items to fly: without a seq-0 home item."""
    return items[1:] if items and is_home_item(items[0]) else items


def item_waypoint(item: MissionItem, origin: tuple[float, float, float]) -> tuple[float, float, float]:
    """The [north, east, down] in m of a flyable item about `origin`; MissionError otherwise."""
    problem = item_problem(item)
    if problem != M.MAV_MISSION_ACCEPTED:
        raise MissionError(f"item {item.seq}: {M.enums['MAV_MISSION_RESULT'][problem].name}")
    if item.frame in LOCAL_FRAMES:
        return item.x * 1e-4, item.y * 1e-4, float(item.z)
    lat0, lon0, alt0 = origin
    north, east, _ = pymap3d.geodetic2ned(item.x * 1e-7, item.y * 1e-7, alt0, lat0, lon0, alt0)
    return float(north), float(east), -float(item.z)


def result_name(result: int, enum: str = "MAV_MISSION_RESULT") -> str:
    """The name of a result (a MISSION_ACK type, a COMMAND_ACK's MAV_RESULT), or the enum and
    number of one this dialect does not know."""
    entry = M.enums[enum].get(result)
    return entry.name if entry else f"{enum} {result}"


class MissionServer:
    """The vehicle's side of the mission protocol (sans I/O: call `handle` and `poll`).

    `send(msg)` sends a message to the ground station; `on_mission(items)` is called when an
    upload completes and the new mission replaces the old one, unless it raises MissionError: the
    upload is then refused (MISSION_ACK MAV_MISSION_UNSUPPORTED) and the old mission stays.
    `item_check(item)` -> MAV_MISSION_RESULT checks each item as it arrives (default
    `item_problem`: waypoints only). With `uploads=False` (a vehicle without guidance) every upload
    is refused with MAV_MISSION_UNSUPPORTED. `mission_type` is the list it keeps (a fence server's:
    MAV_MISSION_TYPE_FENCE); `keep_fence` adds one for the geofence.
    """

    HANDLED = frozenset({"MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_REQUEST_LIST",
                         "MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK", "MISSION_CLEAR_ALL"})

    def __init__(self, send: Callable[[Any], None], on_mission: Callable[[list[MissionItem]], None],
                 *, timeout_s: float = TIMEOUT_S, retries: int = RETRIES, uploads: bool = True,
                 item_check: Callable[[MissionItem], int] = item_problem,
                 mission_type: int = M.MAV_MISSION_TYPE_MISSION) -> None:
        self.send = send
        self.item_check = item_check
        self.mission_type = mission_type
        self.fence_server: MissionServer | None = None  # the geofence's, once `keep_fence` is called
        self.uploads = uploads
        self.on_mission = on_mission
        self.timeout_s = timeout_s
        self.retries = retries
        self.items: list[MissionItem] = []
        self.uploads_completed = 0
        self.uploads_failed = 0
        self._staging: list[MissionItem] | None = None
        self._peer = (0, 0)
        self._requested_at = 0.0
        self._attempts = 0
        self._count = 0

    def keep_fence(self, on_fence: Callable[[list[MissionItem]], None]) -> MissionServer:
        """Keep a geofence too (mission_type FENCE, items `fence_item_problem` accepts) in a server
        of its own, which calls `on_fence(items)` as `on_mission` is called."""
        self.fence_server = MissionServer(self.send, on_fence, timeout_s=self.timeout_s, retries=self.retries,
                                          uploads=self.uploads, item_check=fence_item_problem,
                                          mission_type=M.MAV_MISSION_TYPE_FENCE)
        return self.fence_server

    def handle(self, msg: Any, now: float) -> bool:
        """Process one message from the ground station; False when it is not a mission message."""
        kind = msg.get_type()
        if kind not in self.HANDLED:
            return False
        peer = (msg.get_srcSystem(), msg.get_srcComponent())
        mission_type = getattr(msg, "mission_type", M.MAV_MISSION_TYPE_MISSION)
        if mission_type == M.MAV_MISSION_TYPE_FENCE and self.fence_server is not None:
            return self.fence_server.handle(msg, now)
        if mission_type != self.mission_type:
            self._other_mission_type(kind, peer, msg.mission_type)
        elif kind == "MISSION_COUNT":
            self._start_upload(peer, msg.count, now)
        elif kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            self._receive_item(peer, MissionItem.from_message(msg), now)
        elif kind == "MISSION_REQUEST_LIST":
            self.send(M.MAVLink_mission_count_message(*peer, len(self.items), self.mission_type))
        elif kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            self._send_item(peer, msg.seq, as_int=kind == "MISSION_REQUEST_INT")
        elif kind == "MISSION_CLEAR_ALL":
            self._staging = None
            self._commit([])
            self._ack(peer, M.MAV_MISSION_ACCEPTED)
        elif kind == "MISSION_ACK" and self._staging is not None and peer == self._peer:
            self._fail(peer, None)  # the ground station cancelled the upload
        return True

    def poll(self, now: float) -> None:
        """Re-request a missing item after the timeout; cancel the upload after the retries."""
        if self.fence_server is not None:
            self.fence_server.poll(now)
        if self._staging is None or now - self._requested_at < self.timeout_s:
            return
        if self._attempts >= self.retries:
            self._fail(self._peer, M.MAV_MISSION_OPERATION_CANCELLED)
            return
        self._attempts += 1
        self._request_next(now)

    # -- upload ---------------------------------------------------------------------------
    def _start_upload(self, peer: tuple[int, int], count: int, now: float) -> None:
        self._peer = peer
        if not self.uploads:
            self._fail(peer, M.MAV_MISSION_UNSUPPORTED)
            return
        if count == 0:
            self._staging = None
            self._commit([])
            self._ack(peer, M.MAV_MISSION_ACCEPTED)
            return
        self._staging = []
        self._attempts = 0
        self._count = count
        self._request_next(now)

    def _request_next(self, now: float) -> None:
        self._requested_at = now
        self.send(M.MAVLink_mission_request_int_message(
            *self._peer, len(self._staging), self.mission_type))

    def _receive_item(self, peer: tuple[int, int], item: MissionItem, now: float) -> None:
        if self._staging is None or peer != self._peer:
            return
        if item.seq != len(self._staging):
            if item.seq > len(self._staging):
                self._fail(peer, M.MAV_MISSION_INVALID_SEQUENCE)
            return  # a repeat of an item we already have: ignore it
        problem = M.MAV_MISSION_ACCEPTED if is_home_item(item) else self.item_check(item)
        if problem != M.MAV_MISSION_ACCEPTED:
            self._fail(peer, problem)
            return
        self._staging.append(replace(item, current=int(item.seq == 0)))
        self._attempts = 0
        if len(self._staging) < self._count:
            self._request_next(now)
            return
        items, self._staging = self._staging, None
        try:
            self._commit(items)
        except MissionError:  # the vehicle says why (a STATUSTEXT) before raising it
            self.uploads_failed += 1
            self._ack(peer, M.MAV_MISSION_UNSUPPORTED)
            return
        self._ack(peer, M.MAV_MISSION_ACCEPTED)

    def _commit(self, items: list[MissionItem]) -> None:
        self.on_mission(items)  # MissionError: refused, the old mission stays
        self.items = items
        self.uploads_completed += 1

    def _fail(self, peer: tuple[int, int], result: int | None) -> None:
        self._staging = None
        self.uploads_failed += 1
        if result is not None:
            self._ack(peer, result)

    def _ack(self, peer: tuple[int, int], result: int) -> None:
        self.send(M.MAVLink_mission_ack_message(*peer, result, self.mission_type))

    # -- download -------------------------------------------------------------------------
    def _send_item(self, peer: tuple[int, int], seq: int, *, as_int: bool) -> None:
        if not 0 <= seq < len(self.items):
            self._ack(peer, M.MAV_MISSION_INVALID_SEQUENCE)
            return
        item = self.items[seq]
        if as_int:
            self.send(item.message(*peer, self.mission_type))
            return
        scale = 1e-4 if item.frame in LOCAL_FRAMES else 1e-7
        frame = M.MAV_FRAME_GLOBAL_RELATIVE_ALT if item.frame in GLOBAL_FRAMES else item.frame
        self.send(M.MAVLink_mission_item_message(
            *peer, item.seq, frame, item.command, item.current, item.autocontinue, item.param1,
            item.param2, item.param3, item.param4, item.x * scale, item.y * scale, item.z,
            self.mission_type))

    def _other_mission_type(self, kind: str, peer: tuple[int, int], mission_type: int) -> None:
        """Rally points (and the geofence, unless `keep_fence`): none to download;
        uploads refused."""
        if kind == "MISSION_REQUEST_LIST":
            self.send(M.MAVLink_mission_count_message(*peer, 0, mission_type))
        elif kind == "MISSION_COUNT":
            self.send(M.MAVLink_mission_ack_message(*peer, M.MAV_MISSION_UNSUPPORTED, mission_type))
