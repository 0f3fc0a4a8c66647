"""The ground station's MAVLink link to one vehicle.

`MavlinkLink(url)` opens a pymavlink connection (`udpin:HOST:PORT`, `udpout:HOST:PORT`,
`tcp:HOST:PORT`, or a serial device with `baud`) speaking MAVLink 2 as our own system and
component, and runs two threads: a reader (parse, record the .tlog, decode into samples, hand
responses to the command that waits for them) and a 10 Hz timer (GCS HEARTBEAT at 1 Hz, link
loss after `link_timeout_s` without the vehicle's HEARTBEAT, MANUAL_CONTROL streaming). The
streams, AUTOPILOT_VERSION (the numbering of the vehicle's modes, unless `mode_numbering` gives it)
and AVAILABLE_MODES (their names) are requested again when the link comes back and when the vehicle
reboots (the decoder's `reboot` event), however quickly it came back.

Commands block the calling thread until the vehicle answers, with the protocol's timeouts and
retries: `set_mode` (MAV_CMD_DO_SET_MODE -> COMMAND_ACK, the custom_mode in the vehicle's
numbering: a vehicle whose AUTOPILOT_VERSION has not come is asked for it first), `fetch_params` (PARAM_REQUEST_LIST ->
PARAM_VALUE ..., missing ones by PARAM_REQUEST_READ), `set_param` (PARAM_SET -> PARAM_VALUE
echo), `upload_mission` / `download_mission` (mission protocol; a failed upload leaves the
vehicle's old mission in place), `set_joystick` (MANUAL_CONTROL at `manual_rate_hz` while the
operator's setpoints keep arriving), `send_guidance_setpoints` (SET_POSITION_TARGET_LOCAL_NED
and SET_ATTITUDE_TARGET: LLC setpoints, e.g. from the operator) and `stream_guidance` (the same
two messages at `guidance_rate_hz` from the timer, from the ground station's guidance for a
vehicle without its own, while the link is up and the setpoints keep being updated).
"""

from __future__ import annotations

import contextlib
import hashlib
import math
import queue
import select
import socket
import threading
import time
from pathlib import Path
from typing import Any, Callable, Iterator

from sim.frames import euler_to_quaternion
from telemetry.mavlink.decoder import SampleDecoder
from telemetry.mavlink.dialect import (
    DIALECT,
    GCS_COMPONENT_ID,
    GCS_SYSTEM_ID,
    VEHICLE_COMPONENT_ID,
    mavlink,
    mavutil,
    mode_number,
)
from telemetry.mavlink.encoder import DEFAULT_RATES_HZ
from telemetry.mavlink.manual import manual_control_fields
from telemetry.mavlink.mission import RETRIES, TIMEOUT_S, MissionError, MissionItem, result_name
from telemetry.mavlink.tlog import TlogWriter

M = mavlink
HEARTBEAT_PERIOD_S = 1.0
LINK_TIMEOUT_S = 3.0
MANUAL_RATE_HZ = 20.0
MANUAL_HOLD_S = 0.5  # stop MANUAL_CONTROL this long after the operator's last setpoint
GUIDANCE_RATE_HZ = 20.0
GUIDANCE_HOLD_S = 0.5  # stop streaming the guidance's setpoints this long after its last update
COMMAND_TIMEOUT_S = 1.0
COMMAND_RETRIES = 3
TIMER_PERIOD_S = 0.01
REAL32 = M.MAV_PARAM_TYPE_REAL32
GUIDANCE_SETPOINTS = ("roll_deg", "pitch_deg", "yaw_deg", "u_mps", "height_m", "yaw_rate_dps")
POSITION_TARGET_BITS = {
    "height_m": M.POSITION_TARGET_TYPEMASK_Z_IGNORE, "u_mps": M.POSITION_TARGET_TYPEMASK_VX_IGNORE,
    "yaw_deg": M.POSITION_TARGET_TYPEMASK_YAW_IGNORE, "yaw_rate_dps": M.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE,
}
POSITION_TARGET_ALWAYS_IGNORED = (
    M.POSITION_TARGET_TYPEMASK_X_IGNORE | M.POSITION_TARGET_TYPEMASK_Y_IGNORE
    | M.POSITION_TARGET_TYPEMASK_VY_IGNORE | M.POSITION_TARGET_TYPEMASK_VZ_IGNORE
    | M.POSITION_TARGET_TYPEMASK_AX_IGNORE | M.POSITION_TARGET_TYPEMASK_AY_IGNORE
    | M.POSITION_TARGET_TYPEMASK_AZ_IGNORE)
ATTITUDE_TARGET_RATES_IGNORED = (
    M.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE | M.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
    | M.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE | M.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE)


def real32(value: float) -> float:
    """A REAL32 parameter value as the decimal it was set from (0.0199999996 -> 0.02)."""
    return float(f"{value:.7g}")


def _check_setpoint_keys(setpoints: dict[str, float]) -> None:
    unknown = set(setpoints) - set(GUIDANCE_SETPOINTS)
    if unknown:
        raise ValueError(f"unknown setpoint(s) {sorted(unknown)}; known: {', '.join(GUIDANCE_SETPOINTS)}")


class LinkError(Exception):
    """A command got no answer, or the vehicle refused it."""


class ParamRefused(LinkError):
    """The vehicle echoed another value for a PARAM_SET: `kept` is the value it has."""

    def __init__(self, name: str, value: float, kept: float) -> None:
        super().__init__(f"vehicle refused {name}={value:g}: it keeps {kept:g}")
        self.kept = kept


def signing_key(secret: str | bytes) -> bytes:
    """The 32-byte MAVLink 2 secret key from a passphrase (SHA-256, as MAVProxy's `signing setup`)
    or from 64 hex digits."""
    if isinstance(secret, bytes):
        return secret if len(secret) == 32 else hashlib.sha256(secret).digest()
    try:
        raw = bytes.fromhex(secret)
    except ValueError:
        raw = b""
    return raw if len(raw) == 32 else hashlib.sha256(secret.encode()).digest()


def check_port_free(url: str) -> None:
    """OSError (EADDRINUSE) when another socket listens on the UDP port of `url`: pymavlink binds
    with SO_REUSEADDR, as MAVProxy and other ground stations do, and would share the port with
    them, each getting part of the vehicle's traffic."""
    host, _, port = url.split(":", 1)[1].rpartition(":")
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind((host, int(port)))


class _Waiter:
    """A command waiting for messages of some types from the vehicle."""

    def __init__(self, types: frozenset[str]) -> None:
        self.types = types
        self.inbox: queue.Queue[Any] = queue.Queue()

    def get(self, timeout_s: float) -> Any | None:
        try:
            return self.inbox.get(timeout=timeout_s)
        except queue.Empty:
            return None


class MavlinkLink:
    """One vehicle's MAVLink link (see the module docstring)."""

    def __init__(self, url: str, *, baud: int = 57600, source_system: int = GCS_SYSTEM_ID,
                 source_component: int = GCS_COMPONENT_ID, vehicle_system: int | None = None,
                 origin: tuple[float, float, float] | None = None,
                 secret_key: bytes | None = None, tlog_path: str | Path | None = None,
                 on_sample: Callable[[dict[str, Any]], None] | None = None,
                 on_event: Callable[[dict[str, Any]], None] | None = None,
                 link_timeout_s: float = LINK_TIMEOUT_S, manual_rate_hz: float = MANUAL_RATE_HZ,
                 guidance_rate_hz: float = GUIDANCE_RATE_HZ,
                 stream_rates_hz: dict[int, float] | None = None, mode_numbering: str | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.url = url
        self.clock = clock  # heartbeats, link loss, the streams' holds, ages (commands wait in real time)
        self.baud = baud
        self.source_system = source_system
        self.source_component = source_component
        self.secret_key = secret_key
        self.link_timeout_s = link_timeout_s
        self.manual_period_s = 1.0 / manual_rate_hz
        self.guidance_period_s = 1.0 / guidance_rate_hz
        self.stream_rates_hz = dict(DEFAULT_RATES_HZ if stream_rates_hz is None else stream_rates_hz)
        self.stream_rates_hz.pop(M.MAVLINK_MSG_ID_HEARTBEAT, None)
        self.decoder = SampleDecoder(vehicle_system=vehicle_system, origin=origin, mode_numbering=mode_numbering)
        self.on_sample = on_sample or (lambda sample: None)
        self.on_event = on_event or (lambda event: None)
        self.tlog = TlogWriter(tlog_path) if tlog_path is not None else None
        self.link_ok = False
        self.link_losses = 0
        self.read_errors = 0
        self.manual_sent = 0
        self.guidance_sent = 0
        self.last_heartbeat: float | None = None
        self._conn: Any = None
        self._send_lock = threading.Lock()
        self._waiters: list[_Waiter] = []
        self._waiters_lock = threading.Lock()
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._manual: dict[str, int] | None = None
        self._manual_at = 0.0
        self._guidance: dict[str, float] | None = None
        self._guidance_at = 0.0
        self._opened_at = 0.0
        self._version_asked = False

    # -- life cycle -----------------------------------------------------------------------
    def start(self) -> MavlinkLink:
        """Open the connection and start the reader and timer threads (OSError: it cannot be
        opened, e.g. a UDP port another program listens on)."""
        if self.url.startswith(("udpin:", "udp:")):
            check_port_free(self.url)
        self._conn = mavutil.mavlink_connection(
            self.url, baud=self.baud, source_system=self.source_system,
            source_component=self.source_component, dialect=DIALECT, autoreconnect=True)
        self._conn.mav.robust_parsing = True
        self._conn.mav.set_send_callback(self._record_sent)
        if self.secret_key is not None:
            self._conn.setup_signing(self.secret_key, sign_outgoing=True)
        self._opened_at = self.clock()
        for target, name in ((self._read_loop, "mavlink-reader"), (self._timer_loop, "mavlink-timer")):
            thread = threading.Thread(target=target, name=name, daemon=True)
            thread.start()
            self._threads.append(thread)
        return self

    def close(self) -> None:
        """Stop the threads, close the connection and the .tlog."""
        self._stop.set()
        for thread in self._threads:
            thread.join(timeout=2.0)
        self._threads.clear()
        if self._conn is not None:
            self._conn.close()
        if self.tlog is not None:
            self.tlog.close()

    def __enter__(self) -> MavlinkLink:
        return self.start()

    def __exit__(self, *exc: Any) -> None:
        self.close()

    @property
    def vehicle_system(self) -> int | None:
        return self.decoder.vehicle_system

    def status(self) -> dict[str, Any]:
        """Link health and counters, for GET /api/session."""
        now = self.clock()
        signing = self._conn.mav.signing if self._conn is not None else None
        return {
            "url": self.url,
            "link_ok": self.link_ok,
            "vehicle_system": self.vehicle_system,
            "heartbeat_age_s": None if self.last_heartbeat is None else now - self.last_heartbeat,
            "link_losses": self.link_losses,
            "signing": self.secret_key is not None,
            "mission": dict(self.decoder.mission),  # HOME_POSITION, MISSION_CURRENT, MISSION_ITEM_REACHED
            "modes": {**self.decoder.modes,  # AUTOPILOT_VERSION, CURRENT_MODE, AVAILABLE_MODES
                      "available": {str(k): v for k, v in self.decoder.modes["available"].items()}},
            "counters": {**self.decoder.counters.as_dict(), "read_errors": self.read_errors,
                         "manual_control_sent": self.manual_sent,
                         "guidance_setpoints_sent": self.guidance_sent,
                         "signed_accepted": signing.goodsig_count if signing else 0},
        }

    # -- sending --------------------------------------------------------------------------
    def send(self, msg: Any) -> None:
        """Send one message (thread-safe; recorded in the .tlog)."""
        with self._send_lock:
            try:
                self._conn.mav.send(msg)
            except OSError:
                self.read_errors += 1

    def _record_sent(self, msg: Any) -> None:
        if self.tlog is not None:
            self.tlog.write(bytes(msg.get_msgbuf()))

    def _target(self) -> tuple[int, int]:
        if self.vehicle_system is None:
            raise LinkError("no vehicle seen yet (no HEARTBEAT)")
        return self.vehicle_system, VEHICLE_COMPONENT_ID

    # -- reading --------------------------------------------------------------------------
    def _read_loop(self) -> None:
        while not self._stop.is_set():
            try:
                readable, _, _ = select.select([self._conn.fd], [], [], 0.1)
                if not readable:
                    continue
                with self._send_lock:  # pymavlink's UDP recv adds to the client set its write iterates
                    data = self._conn.recv(4096)
            except (OSError, ValueError):
                self.read_errors += 1
                self._stop.wait(0.1)
                continue
            if data:
                self._handle_bytes(data if isinstance(data, (bytes, bytearray)) else data.encode())

    def _handle_bytes(self, data: bytes) -> None:
        try:
            messages = self._conn.mav.parse_buffer(data) or ()
        except Exception:  # pymavlink raises on a few malformed inputs even when robust
            self.decoder.counters.bad_data += 1
            return
        now = self.clock()
        for msg in messages:
            self._handle_message(msg, now)

    def _handle_message(self, msg: Any, now: float) -> None:
        msg_id = msg.get_msgId()
        if msg_id >= 0 and self.tlog is not None:
            self.tlog.write(bytes(msg.get_msgbuf()))
        heartbeats = self.decoder.counters.heartbeats
        sample = self.decoder.feed(msg)
        if self.decoder.counters.heartbeats != heartbeats:
            self._vehicle_heartbeat(now)
        for event in self.decoder.drain_events():
            if event["type"] == "reboot":  # its message intervals are back to its defaults
                self.request_streams()
            self.on_event(event)
        if sample is not None:
            self.on_sample(sample)
        if msg_id >= 0 and msg.get_srcSystem() == self.vehicle_system:
            self._dispatch(msg)

    def _vehicle_heartbeat(self, now: float) -> None:
        self.last_heartbeat = now
        if not self.link_ok:
            recovered = self.link_losses > 0
            self.link_ok = True
            self.request_streams()
            self.on_event({"type": "link_restored" if recovered else "link_up",
                           "vehicle_system": self.vehicle_system})

    def _dispatch(self, msg: Any) -> None:
        kind = msg.get_type()
        with self._waiters_lock:
            for waiter in self._waiters:
                if kind in waiter.types:
                    waiter.inbox.put(msg)

    @contextlib.contextmanager
    def _waiting_for(self, *types: str) -> Iterator[_Waiter]:
        waiter = _Waiter(frozenset(types))
        with self._waiters_lock:
            self._waiters.append(waiter)
        try:
            yield waiter
        finally:
            with self._waiters_lock:
                self._waiters.remove(waiter)

    # -- the timer: heartbeat, link loss, MANUAL_CONTROL -----------------------------------
    def _timer_loop(self) -> None:
        next_heartbeat = next_manual = next_guidance = self.clock()
        while not self._stop.wait(TIMER_PERIOD_S):
            now = self.clock()
            if now >= next_heartbeat:
                next_heartbeat += HEARTBEAT_PERIOD_S
                self.send(M.MAVLink_heartbeat_message(
                    M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE, 3))
            if self.link_ok and now - (self.last_heartbeat or 0.0) > self.link_timeout_s:
                self.link_ok = False
                self.link_losses += 1
                self.on_event({"type": "link_lost", "vehicle_system": self.vehicle_system,
                               "silent_s": now - (self.last_heartbeat or 0.0)})
            if now >= next_manual:
                next_manual = max(next_manual + self.manual_period_s, now)
                self._send_manual(now)
            if now >= next_guidance:
                next_guidance = max(next_guidance + self.guidance_period_s, now)
                self._send_guidance(now)

    def _send_manual(self, now: float) -> None:
        fields = self._manual
        if fields is None or now - self._manual_at > MANUAL_HOLD_S or self.vehicle_system is None:
            return
        self.send(M.MAVLink_manual_control_message(
            self.vehicle_system, fields["x"], fields["y"], fields["z"], fields["r"], 0, 0,
            fields["enabled_extensions"], fields["s"]))
        self.manual_sent += 1

    def _send_guidance(self, now: float) -> None:
        setpoints = self._guidance
        if setpoints is None or now - self._guidance_at > GUIDANCE_HOLD_S or not self.link_ok \
                or self.vehicle_system is None:
            return
        self.send_guidance_setpoints(setpoints)
        self.guidance_sent += 1

    # -- commands -------------------------------------------------------------------------
    def request_streams(self) -> None:
        """Ask the vehicle for each message the decoder needs at its rate (SET_MESSAGE_INTERVAL), and
        once for AUTOPILOT_VERSION and every AVAILABLE_MODES (MAV_CMD_REQUEST_MESSAGE)."""
        if self.vehicle_system is None:
            return
        for msg_id, rate in self.stream_rates_hz.items():
            interval_us = 1e6 / rate if rate > 0 else -1
            self.send(M.MAVLink_command_long_message(
                *self._target(), M.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msg_id, interval_us, 0, 0, 0, 0, 0))
        for msg_id in (M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, M.MAVLINK_MSG_ID_AVAILABLE_MODES):
            self.send(M.MAVLink_command_long_message(
                *self._target(), M.MAV_CMD_REQUEST_MESSAGE, 0, msg_id, 0, 0, 0, 0, 0, 0))

    def command_long(self, command: int, *params: float, timeout_s: float = COMMAND_TIMEOUT_S,
                     retries: int = COMMAND_RETRIES) -> int:
        """Send COMMAND_LONG until its COMMAND_ACK arrives; returns the MAV_RESULT."""
        padded = (list(params) + [0.0] * 7)[:7]
        with self._waiting_for("COMMAND_ACK") as waiter:
            for confirmation in range(retries + 1):
                self.send(M.MAVLink_command_long_message(*self._target(), command, confirmation, *padded))
                deadline = time.monotonic() + timeout_s
                while (left := deadline - time.monotonic()) > 0:
                    ack = waiter.get(left)
                    if ack is not None and ack.command == command:
                        return ack.result
        raise LinkError(f"no COMMAND_ACK for {M.enums['MAV_CMD'][command].name} "
                        f"after {retries + 1} tries")

    def mode_numbering(self, timeout_s: float = COMMAND_TIMEOUT_S) -> str:
        """The numbering of the vehicle's modes: configured, or from its AUTOPILOT_VERSION (asked for
        when it has not come yet, once, for up to `timeout_s`; a vehicle that does not answer is taken
        to number them dialect.MODES, unless its HEARTBEAT's custom_mode is a legacy one)."""
        if self.decoder.modes["by"] in (None, "custom_mode") and not self._version_asked:
            self._version_asked = True  # once: a vehicle that does not answer it is not asked again
            with self._waiting_for("AUTOPILOT_VERSION") as waiter:
                self.send(M.MAVLink_command_long_message(
                    *self._target(), M.MAV_CMD_REQUEST_MESSAGE, 0, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION,
                    0, 0, 0, 0, 0, 0))
                waiter.get(timeout_s)  # the reader has fed it to the decoder before handing it here
        return self.decoder.mode_numbering

    def set_mode(self, mode: str) -> None:
        """Switch the vehicle's operating mode (MAV_CMD_DO_SET_MODE with its custom_mode in the
        vehicle's numbering)."""
        number = mode_number(mode, self.mode_numbering())
        result = self.command_long(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, number)
        if result != M.MAV_RESULT_ACCEPTED:
            raise LinkError(f"vehicle refused mode {mode!r}: {result_name(result, 'MAV_RESULT')}")

    def fetch_params(self, timeout_s: float = 5.0, retries: int = COMMAND_RETRIES) -> dict[str, float]:
        """Every parameter of the vehicle (PARAM_REQUEST_LIST; gaps re-read by index)."""
        values: dict[int, tuple[str, float]] = {}
        count = None
        with self._waiting_for("PARAM_VALUE") as waiter:
            self.send(M.MAVLink_param_request_list_message(*self._target()))
            for _ in range(retries + 1):
                deadline = time.monotonic() + timeout_s
                while count is None or len(values) < count:
                    msg = waiter.get(min(COMMAND_TIMEOUT_S, max(deadline - time.monotonic(), 0.0)))
                    if msg is None:
                        break
                    count = msg.param_count
                    values[msg.param_index] = (msg.param_id, real32(msg.param_value))
                if count is not None and len(values) >= count:
                    return dict(values[index] for index in sorted(values))
                for index in range(count or 0):
                    if index not in values:
                        self.send(M.MAVLink_param_request_read_message(*self._target(), b"", index))
                if count is None:
                    self.send(M.MAVLink_param_request_list_message(*self._target()))
        if count is None:
            raise LinkError(f"parameter list not received: no PARAM_VALUE after {retries + 1} "
                            f"PARAM_REQUEST_LIST tries")
        raise LinkError(f"parameter list incomplete: {len(values)} of the vehicle's {count} parameters "
                        f"received after {retries + 1} tries")

    def set_param(self, name: str, value: float, timeout_s: float = COMMAND_TIMEOUT_S,
                  retries: int = COMMAND_RETRIES) -> float:
        """PARAM_SET until the vehicle echoes PARAM_VALUE; returns the value it confirms.
        LinkError when it keeps another value (refused) or does not answer."""
        with self._waiting_for("PARAM_VALUE") as waiter:
            for _ in range(retries + 1):
                self.send(M.MAVLink_param_set_message(*self._target(), name.encode(), value, REAL32))
                deadline = time.monotonic() + timeout_s
                while (left := deadline - time.monotonic()) > 0:
                    echo = waiter.get(left)
                    if echo is None or echo.param_id != name:
                        continue
                    if not math.isclose(echo.param_value, value, rel_tol=1e-6, abs_tol=1e-9):
                        raise ParamRefused(name, value, real32(echo.param_value))
                    return real32(echo.param_value)
        raise LinkError(f"no PARAM_VALUE for {name} after {retries + 1} tries")

    def upload_mission(self, items: list[MissionItem], *, timeout_s: float = TIMEOUT_S,
                       retries: int = RETRIES, mission_type: int = M.MAV_MISSION_TYPE_MISSION) -> None:
        """Upload a mission (MISSION_COUNT, then one MISSION_ITEM_INT per MISSION_REQUEST_INT,
        until MISSION_ACK), or with `mission_type` MAV_MISSION_TYPE_FENCE a geofence
        (telemetry.geofence.fence_items). MissionError when the vehicle refuses it or stops
        answering: the vehicle then keeps its old one."""
        target = self._target()
        what = "mission" if mission_type == M.MAV_MISSION_TYPE_MISSION else "fence"
        with self._waiting_for("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK") as waiter:
            last = M.MAVLink_mission_count_message(*target, len(items), mission_type)
            self.send(last)
            attempts = 0
            while True:
                msg = waiter.get(timeout_s)
                if msg is None:
                    attempts += 1
                    if attempts > retries:
                        self.send(M.MAVLink_mission_ack_message(
                            *target, M.MAV_MISSION_OPERATION_CANCELLED, mission_type))
                        raise MissionError(f"{what} upload timed out after {retries + 1} tries")
                    self.send(last)
                    continue
                if getattr(msg, "mission_type", 0) != mission_type:
                    continue
                if msg.get_type() == "MISSION_ACK":
                    if msg.type != M.MAV_MISSION_ACCEPTED:
                        raise MissionError(f"vehicle refused the {what}: {result_name(msg.type)}")
                    return
                if not 0 <= msg.seq < len(items):
                    raise MissionError(f"vehicle asked for item {msg.seq} of {len(items)}")
                attempts = 0
                last = items[msg.seq].message(*target, mission_type)
                self.send(last)

    def download_mission(self, *, timeout_s: float = TIMEOUT_S, retries: int = RETRIES,
                         mission_type: int = M.MAV_MISSION_TYPE_MISSION) -> list[MissionItem]:
        """The vehicle's mission, or its geofence with `mission_type` MAV_MISSION_TYPE_FENCE
        (MISSION_REQUEST_LIST -> MISSION_COUNT -> MISSION_REQUEST_INT ...)."""
        target = self._target()
        with self._waiting_for("MISSION_COUNT", "MISSION_ITEM_INT") as waiter:
            count = self._request(waiter, M.MAVLink_mission_request_list_message(
                *target, mission_type), "MISSION_COUNT", None, timeout_s, retries, mission_type).count
            items = []
            for seq in range(count):
                msg = self._request(waiter, M.MAVLink_mission_request_int_message(
                    *target, seq, mission_type), "MISSION_ITEM_INT", seq, timeout_s, retries, mission_type)
                items.append(MissionItem.from_message(msg))
            self.send(M.MAVLink_mission_ack_message(*target, M.MAV_MISSION_ACCEPTED, mission_type))
        return items

    def _request(self, waiter: _Waiter, request: Any, kind: str, seq: int | None,
                 timeout_s: float, retries: int, mission_type: int = M.MAV_MISSION_TYPE_MISSION) -> Any:
        for _ in range(retries + 1):
            self.send(request)
            deadline = time.monotonic() + timeout_s
            while (left := deadline - time.monotonic()) > 0:
                msg = waiter.get(left)
                if (msg is not None and msg.get_type() == kind and msg.mission_type == mission_type
                        and (seq is None or msg.seq == seq)):
                    return msg
        raise MissionError(f"mission download: no {kind} after {retries + 1} tries")

    def set_joystick(self, setpoints: dict[str, float]) -> None:
        """The operator's latest joystick setpoints (see manual.py); streamed as MANUAL_CONTROL at
        the fixed rate until they stop arriving for MANUAL_HOLD_S."""
        self._manual = manual_control_fields(setpoints)
        self._manual_at = self.clock()

    def stream_guidance(self, setpoints: dict[str, float] | None) -> None:
        """The ground guidance's latest setpoints (keys of GUIDANCE_SETPOINTS), sent by the timer
        with `send_guidance_setpoints` at the fixed rate while the link is up and they keep being
        updated (GUIDANCE_HOLD_S); None stops at once."""
        if setpoints is not None:
            _check_setpoint_keys(setpoints)
        self._guidance_at = self.clock()
        self._guidance = setpoints

    def send_guidance_setpoints(self, setpoints: dict[str, float]) -> None:
        """Low-level setpoints from the ground station (its guidance or its operator), for a vehicle's
        LLC: SET_POSITION_TARGET_LOCAL_NED carries height_m (z = -height), u_mps (vx in
        MAV_FRAME_BODY_OFFSET_NED), yaw_deg and yaw_rate_dps, each field flagged ignored when not
        given; SET_ATTITUDE_TARGET carries roll_deg and pitch_deg (with the yaw) when either is given."""
        _check_setpoint_keys(setpoints)
        target = self._target()
        rad = math.pi / 180.0
        time_ms = int((self.clock() - self._opened_at) * 1e3) & 0xFFFFFFFF
        mask = POSITION_TARGET_ALWAYS_IGNORED
        for key, bit in POSITION_TARGET_BITS.items():
            if key not in setpoints:
                mask |= bit
        self.send(M.MAVLink_set_position_target_local_ned_message(
            time_ms, *target, M.MAV_FRAME_BODY_OFFSET_NED, mask, 0, 0, -setpoints.get("height_m", 0.0),
            setpoints.get("u_mps", 0.0), 0, 0, 0, 0, 0, setpoints.get("yaw_deg", 0.0) * rad,
            setpoints.get("yaw_rate_dps", 0.0) * rad))
        if "roll_deg" in setpoints or "pitch_deg" in setpoints:
            q = euler_to_quaternion(setpoints.get("roll_deg", 0.0) * rad, setpoints.get("pitch_deg", 0.0) * rad,
                                    setpoints.get("yaw_deg", 0.0) * rad)
            self.send(M.MAVLink_set_attitude_target_message(
                time_ms, *target, ATTITUDE_TARGET_RATES_IGNORED, list(q), 0, 0, 0, 0))
