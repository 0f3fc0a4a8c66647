"""The vehicle's end of a MAVLink link: what makes a flight controller a MAVLink airship.

`VehicleEndpoint` streams telemetry (encoder.TelemetryStreamer, HEARTBEAT with MAV_TYPE_AIRSHIP
included) and answers the ground station: parameters (PARAM_REQUEST_LIST / _READ / PARAM_SET,
every answer a PARAM_VALUE; a refused PARAM_SET also a STATUSTEXT naming the limit), missions
(mission.MissionServer; `item_check` checks each uploaded item), modes (MAV_CMD_DO_SET_MODE and
SET_MODE with dialect.MODES' custom_mode; a mode change is also a STATUSTEXT naming the mode, e.g.
"Mode Frozen (custom_mode 100)"), MAV_CMD_SET_MESSAGE_INTERVAL, HOME_POSITION (at 1 Hz and on
MAV_CMD_REQUEST_MESSAGE or MAV_CMD_GET_HOME_POSITION; MISSION_CURRENT at 1 Hz in the waypoint mode,
MISSION_ITEM_REACHED per waypoint reached), MAV_CMD_REQUEST_MESSAGE for AVAILABLE_MODES (all, or the one
of index param2), CURRENT_MODE and AUTOPILOT_VERSION (also MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
flight_sw_version dialect.VEHICLE_SW_VERSION, the numbering of its modes), MANUAL_CONTROL (joystick setpoints, see manual.py) and
SET_POSITION_TARGET_LOCAL_NED / SET_ATTITUDE_TARGET (setpoints from a ground station's guidance).
It has no MAVLink FTP: each FILE_TRANSFER_PROTOCOL request is answered by a NAK (UnknownCommand),
so that a ground station that tries it first (MAVProxy's parameter download) falls back at once.
With `missions=False` (a vehicle without guidance) mission uploads are refused
(MISSION_ACK MAV_MISSION_UNSUPPORTED), AUTOPILOT_VERSION does not claim MISSION_INT and AVAILABLE_MODES
has no waypoint mode.
It is single-threaded and non-blocking: call `poll(now)` and `send_telemetry(sample, tick)` from
the vehicle's loop. The flight itself is reached through the `VehicleHandlers` callbacks.

With a secret key, every outgoing frame is signed and incoming frames that are unsigned or
wrongly signed are rejected (counted in `status()`: signing_rejected, bad_signature).
"""

from __future__ import annotations

import math
import select
import struct
from dataclasses import dataclass
from typing import Any, Callable

from sim.frames import quaternion_to_euler
from telemetry.mavlink.dialect import (
    DIALECT,
    HOLD,
    MODE_LABELS,
    MODES,
    VEHICLE_COMPONENT_ID,
    VEHICLE_SYSTEM_ID,
    flight_sw_version,
    mavlink,
    mavutil,
    mode_name,
    mode_number,
)
from telemetry.mavlink.encoder import TelemetryStreamer, available_modes, statustexts
from telemetry.mavlink.manual import setpoints_from_manual_control
from telemetry.mavlink.mission import MissionItem, MissionServer, item_problem
from telemetry.mavlink.params import refusal_text

M = mavlink
DEG = 180.0 / math.pi
REAL32 = M.MAV_PARAM_TYPE_REAL32
FTP_HEADER = struct.Struct("<HBBBBBBI")  # MAVLink FTP: seq, session, opcode, size, req_opcode, burst, pad, offset
FTP_NAK, FTP_UNKNOWN_COMMAND = 129, 7


@dataclass
class VehicleHandlers:
    """How the endpoint reaches the flight controller (each called from `poll`).

    params() -> name -> value; set_param(name, value) -> the value now in force (ValueError
    when refused); set_mode(name) -> accepted?; setpoints(dict, now) for joystick and guidance
    setpoints (keys roll_deg, pitch_deg, yaw_deg, u_mps, height_m, yaw_rate_dps); mission(items) when an
    upload completes."""

    params: Callable[[], dict[str, float]]
    set_param: Callable[[str, float], float]
    set_mode: Callable[[str], bool]
    setpoints: Callable[[dict[str, float], float], None]
    mission: Callable[[list[MissionItem]], None]


class VehicleEndpoint:
    """A MAVLink vehicle on `url` (see the module docstring)."""

    def __init__(self, url: str, handlers: VehicleHandlers, *, origin: tuple[float, float, float],
                 system: int = VEHICLE_SYSTEM_ID, component: int = VEHICLE_COMPONENT_ID,
                 secret_key: bytes | None = None, baud: int = 57600, missions: bool = True,
                 item_check: Callable[[MissionItem], int] = item_problem) -> None:
        self.handlers = handlers
        self.conn = mavutil.mavlink_connection(url, baud=baud, source_system=system,
                                               source_component=component, dialect=DIALECT,
                                               autoreconnect=True)
        self.conn.mav.robust_parsing = True
        if secret_key is not None:
            self.conn.setup_signing(secret_key, sign_outgoing=True,
                                    allow_unsigned_callback=lambda mav, msg_id: False)
        self.system = system
        self.streamer = TelemetryStreamer(origin=origin)
        self.missions = MissionServer(self.send, handlers.mission, uploads=missions, item_check=item_check)
        self.modes = [m for m in MODES.values() if missions or m != "waypoint"] + [HOLD]  # AVAILABLE_MODES'
        self._sample: dict[str, Any] = {}  # the last one streamed, for CURRENT_MODE on request
        self._text_id = 0  # of the last STATUSTEXT sent in chunks
        self.counts = {"commands": 0, "bad_data": 0, "manual_control": 0, "position_target": 0,
                       "attitude_target": 0, "param_set": 0, "param_refused": 0, "mode_refused": 0}

    def close(self) -> None:
        self.conn.close()

    def send(self, msg: Any) -> None:
        try:
            self.conn.mav.send(msg)
        except OSError:
            pass  # nobody listening yet (udpout before the ground station starts)

    def status(self) -> dict[str, int]:
        signing = self.conn.mav.signing
        return {**self.counts, "signing_rejected": signing.reject_count,
                "bad_signature": signing.badsig_count,
                "missions_completed": self.missions.uploads_completed,
                "missions_failed": self.missions.uploads_failed}

    # -- telemetry ------------------------------------------------------------------------
    def send_telemetry(self, sample: dict[str, Any], tick: int) -> None:
        """The messages due at this 50 Hz tick for this sample."""
        self._sample = sample
        for msg in self.streamer.messages(sample, tick):
            self.send(msg)

    def send_text(self, severity: int, text: str) -> None:
        """A STATUSTEXT, in MAVLink 2 chunks when it is longer than 50 bytes (encoder.statustexts)."""
        self._text_id = self._text_id % 65535 + 1
        for msg in statustexts(severity, text, self._text_id):
            self.send(msg)

    def send_event(self, event: dict[str, Any]) -> None:
        """A controller event as STATUSTEXT ("failsafe" and the like as warnings; a mode change names
        the mode and its custom_mode; a geofence breach is its message, a warning, whose first
        chunk names the shape: control.guidance_runner.breached_fence reads it back);
        "waypoint_reached" also as MISSION_ITEM_REACHED."""
        kind = event.get("type", "event")
        if kind == "mode" and event.get("to") in MODE_LABELS:
            text = f"Mode {MODE_LABELS[event['to']]} (custom_mode {mode_number(event['to'])})"
        elif kind == "geofence_breach":
            text = event["message"]  # control.guidance_runner.breach_message
        else:
            details = " ".join(f"{k}={v}" for k, v in event.items() if k not in ("type", "t", "changes"))
            text = f"{kind} {details}".strip()
        warning = kind.startswith("failsafe") or kind == "geofence_breach"
        severity = M.MAV_SEVERITY_WARNING if warning else M.MAV_SEVERITY_INFO
        self.send_text(severity, text)
        if kind == "waypoint_reached":
            self.send(M.MAVLink_mission_item_reached_message(self.streamer.mission_seq(int(event["index"]))))

    # -- incoming -------------------------------------------------------------------------
    def poll(self, now: float) -> None:
        """Read and answer everything that has arrived; never blocks."""
        while True:
            try:
                readable, _, _ = select.select([self.conn.fd], [], [], 0)
                data = self.conn.recv(4096) if readable else b""
            except (OSError, ValueError):
                data = b""
            if not data:
                break
            try:
                messages = self.conn.mav.parse_buffer(data) or ()
            except Exception:  # pymavlink raises on a few malformed inputs even when robust
                self.counts["bad_data"] += 1
                continue
            for msg in messages:
                self._handle(msg, now)
        self.missions.poll(now)

    def _handle(self, msg: Any, now: float) -> None:
        if msg.get_msgId() < 0:
            self.counts["bad_data"] += 1
            return
        target = getattr(msg, "target_system", self.system)
        if target not in (0, self.system) or self.missions.handle(msg, now):
            return
        handler = self._HANDLERS.get(msg.get_type())
        if handler is not None:
            handler(self, msg, now)

    def _param_value(self, name: str, value: float, index: int, count: int) -> Any:
        return M.MAVLink_param_value_message(name.encode(), value, REAL32, count, index)

    def _param_request_list(self, msg: Any, now: float) -> None:
        params = self.handlers.params()
        for index, (name, value) in enumerate(params.items()):
            self.send(self._param_value(name, value, index, len(params)))

    def _param_request_read(self, msg: Any, now: float) -> None:
        params = self.handlers.params()
        names = list(params)
        if 0 <= msg.param_index < len(names):
            name = names[msg.param_index]
        elif msg.param_id in params:
            name = msg.param_id
        else:
            return
        self.send(self._param_value(name, params[name], names.index(name), len(names)))

    def _param_set(self, msg: Any, now: float) -> None:
        params = self.handlers.params()
        if msg.param_id not in params:
            return  # the protocol's answer to an unknown name: silence
        self.counts["param_set"] += 1
        try:
            self.handlers.set_param(msg.param_id, msg.param_value)
        except ValueError as exc:
            self.counts["param_refused"] += 1
            self.send_text(M.MAV_SEVERITY_WARNING, refusal_text(msg.param_id, msg.param_value, exc))
        params = self.handlers.params()
        names = list(params)
        self.send(self._param_value(msg.param_id, params[msg.param_id],
                                    names.index(msg.param_id), len(names)))

    def _command_long(self, msg: Any, now: float) -> None:
        self.counts["commands"] += 1
        if msg.command == M.MAV_CMD_DO_SET_MODE:
            result = self._set_mode(int(msg.param2))
        elif msg.command == M.MAV_CMD_SET_MESSAGE_INTERVAL:
            ok = self.streamer.set_interval(int(msg.param1), msg.param2)
            result = M.MAV_RESULT_ACCEPTED if ok else M.MAV_RESULT_DENIED
        elif msg.command == M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES or (
                msg.command == M.MAV_CMD_REQUEST_MESSAGE and int(msg.param1) == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION):
            self._autopilot_version()
            result = M.MAV_RESULT_ACCEPTED
        elif msg.command == M.MAV_CMD_REQUEST_MESSAGE and int(msg.param1) == M.MAVLINK_MSG_ID_AVAILABLE_MODES:
            answers = available_modes(self.modes, int(msg.param2))
            for answer in answers:
                self.send(answer)
            result = M.MAV_RESULT_ACCEPTED if answers else M.MAV_RESULT_DENIED
        elif msg.command == M.MAV_CMD_REQUEST_MESSAGE and int(msg.param1) == M.MAVLINK_MSG_ID_CURRENT_MODE:
            self.send(self.streamer.current_mode(self._sample))
            result = M.MAV_RESULT_ACCEPTED
        elif msg.command == M.MAV_CMD_GET_HOME_POSITION or (
                msg.command == M.MAV_CMD_REQUEST_MESSAGE and int(msg.param1) == M.MAVLINK_MSG_ID_HOME_POSITION):
            self.send(self.streamer.home_position())
            result = M.MAV_RESULT_ACCEPTED
        else:
            result = M.MAV_RESULT_UNSUPPORTED
        self.send(M.MAVLink_command_ack_message(msg.command, result, 0, 0,
                                                msg.get_srcSystem(), msg.get_srcComponent()))

    def _set_mode_message(self, msg: Any, now: float) -> None:
        self._set_mode(msg.custom_mode)

    def _set_mode(self, custom_mode: int) -> int:
        """An operating mode's custom_mode (HOLD and unknown numbers are refused)."""
        if custom_mode in MODES and self.handlers.set_mode(mode_name(custom_mode)):
            return M.MAV_RESULT_ACCEPTED
        self.counts["mode_refused"] += 1
        return M.MAV_RESULT_DENIED

    def _autopilot_version(self) -> None:
        capabilities = (M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                        | M.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                        | M.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET)
        if self.missions.uploads:
            capabilities |= M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
        self.send(M.MAVLink_autopilot_version_message(
            capabilities, flight_sw_version(), 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 0))

    def _file_transfer(self, msg: Any, now: float) -> None:
        if len(msg.payload) < FTP_HEADER.size:
            self.counts["bad_data"] += 1
            return
        seq, session, opcode, *_ = FTP_HEADER.unpack_from(bytes(msg.payload))
        nak = FTP_HEADER.pack((seq + 1) & 0xFFFF, session, FTP_NAK, 1, opcode, 0, 0, 0) + bytes([FTP_UNKNOWN_COMMAND])
        self.send(M.MAVLink_file_transfer_protocol_message(0, msg.get_srcSystem(), msg.get_srcComponent(),
                                                           list(nak.ljust(251, b"\0"))))

    def _manual_control(self, msg: Any, now: float) -> None:
        self.counts["manual_control"] += 1
        setpoints = setpoints_from_manual_control(msg)
        if setpoints:
            self.handlers.setpoints(setpoints, now)

    def _position_target(self, msg: Any, now: float) -> None:
        self.counts["position_target"] += 1
        setpoints = {}
        if not msg.type_mask & M.POSITION_TARGET_TYPEMASK_Z_IGNORE:
            setpoints["height_m"] = -msg.z
        if not msg.type_mask & M.POSITION_TARGET_TYPEMASK_VX_IGNORE:
            setpoints["u_mps"] = msg.vx
        if not msg.type_mask & M.POSITION_TARGET_TYPEMASK_YAW_IGNORE:
            setpoints["yaw_deg"] = msg.yaw * DEG
        if not msg.type_mask & M.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE:
            setpoints["yaw_rate_dps"] = msg.yaw_rate * DEG
        elif "yaw_deg" in setpoints:
            setpoints["yaw_rate_dps"] = None  # a yaw without a yaw rate: back to the yaw loop
        if setpoints:
            self.handlers.setpoints(setpoints, now)

    def _attitude_target(self, msg: Any, now: float) -> None:
        self.counts["attitude_target"] += 1
        if msg.type_mask & M.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE:
            return
        roll, pitch, _ = quaternion_to_euler(*msg.q)  # yaw travels in SET_POSITION_TARGET_LOCAL_NED
        self.handlers.setpoints({"roll_deg": roll * DEG, "pitch_deg": pitch * DEG}, now)

    _HANDLERS: dict[str, Callable[[VehicleEndpoint, Any, float], None]] = {
        "PARAM_REQUEST_LIST": _param_request_list,
        "PARAM_REQUEST_READ": _param_request_read,
        "PARAM_SET": _param_set,
        "COMMAND_LONG": _command_long,
        "SET_MODE": _set_mode_message,
        "FILE_TRANSFER_PROTOCOL": _file_transfer,
        "MANUAL_CONTROL": _manual_control,
        "SET_POSITION_TARGET_LOCAL_NED": _position_target,
        "SET_ATTITUDE_TARGET": _attitude_target,
    }
