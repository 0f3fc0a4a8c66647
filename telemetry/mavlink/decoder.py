"""MAVLink messages from one vehicle -> flight-log samples (field names of telemetry.columns).

The decoder keeps the vehicle's latest known state as one sample dict and hands out a copy each
time the frame message (ATTITUDE, the vehicle's fastest stream) arrives. It never raises on what
comes off the wire: bad frames, other systems' traffic and messages it does not decode are counted
in `LinkCounters` and otherwise ignored.

Message -> sample fields (units as in the flight-log spec):
- HEARTBEAT: mode, a change is an event: an airship autopilot of this project's kind (type
  MAV_TYPE_AIRSHIP, autopilot dialect.VEHICLE_AUTOPILOT) by its custom_mode in the vehicle's
  numbering (dialect.MODES, or LEGACY_MODES for a vehicle older than dialect.VEHICLE_SW_VERSION),
  HOLD as the mode the vehicle holds in (CURRENT_MODE's intended_custom_mode, else the mode it was
  in); any other vehicle by pymavlink's name for the mode, or its AVAILABLE_MODES name for one
  pymavlink does not name, prefixed `other:` (e.g. `other:LOITER`).
- AUTOPILOT_VERSION: the numbering (`mode_numbering` None: by flight_sw_version, and until it
  comes a custom_mode only the legacy numbering has, 3 or 4, is read by it; or the one given).
- CURRENT_MODE, AVAILABLE_MODES: `modes` (the numbering, the custom_mode flown, its name, its
  standard mode, the intended custom_mode, whether the vehicle holds, the names of the available
  modes), shown in the link's status.
- SYS_STATUS: battery_motor_v (voltage_battery) unless BATTERY_STATUS reports the motor battery.
- BATTERY_STATUS: battery_motor_v (battery_function PROPULSION), battery_cpu_v (AVIONICS).
- ATTITUDE: roll/pitch/yaw_deg, p/q/r_dps; its time_boot_ms going back by more than 1 s is a
  reboot (an event), however fast the vehicle came back.
- LOCAL_POSITION_NED: north/east/down_m, height_m, vn/ve/vd_mps, u/v/w_mps (eq 2.1 with ATTITUDE).
- GLOBAL_POSITION_INT: position and velocity from lat/lon/relative_alt about `origin`, used only
  while no LOCAL_POSITION_NED has arrived; lat/lon 0,0 (no fix yet) is no position.
- HOME_POSITION, GPS_RAW_INT: without a configured origin, the origin is the vehicle's home or its
  first valid fix (fix_type 2D or better, not at 0,0), whichever comes first (an `origin` event).
- GPS_RAW_INT: gps_sats.
- SERVO_OUTPUT_RAW: servo1..4_cmd_deg from servo1..4_raw by eq 4.1 (alpha = 100 (PW - 0.6) - 90).
- ACTUATOR_OUTPUT_STATUS: ACTUATOR_COLUMNS, actuator[0:4] thrust1..4_cmd_n, [4:8] thrust1..4_n,
  [8:12] servo1..4_deg (bit n of `active` set when actuator[n] is known).
- DISTANCE_SENSOR (downward sonar): sonar_m, an extra field after the spec's columns.
- WIND_COV: wind_n/e/d_mps.
- NAMED_VALUE_FLOAT: the columns of NAMED_VALUE_COLUMNS, each named by the column without its
  unit suffix (roll_d, pitch_d, yaw_d, u_d, height_d, yaw_rate_d, fx_thrust, fz_thrust,
  mx_thrust, my_thrust, mz_thrust, airspeed, xtrack, vtrack, wp_index); NaN means blank.
- STATUSTEXT: an event.
- HOME_POSITION, MISSION_CURRENT, MISSION_ITEM_REACHED: `mission` (home [lat, lon, alt], the seq
  flown to, the last seq reached and how many were), shown in the link's status.

Sequence numbers are tracked for every frame of the vehicle's system, whatever its message id: a
frame of an id outside the dialect (ArduPilot's 150, 152, ...) is counted as `unknown` but fills
its place in the sequence between two checked frames (`vehicle_unknown`), so it is not taken for
a drop. A frame with a bad CRC is a lost one (its header cannot be trusted): it is counted in
`bad_crc` and, by the gap it leaves, in `drops`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Callable

import pymap3d

from telemetry.columns import COLUMNS, INTEGER_COLUMNS, THRUSTERS
from telemetry.mavlink.dialect import (
    BLIMP,
    HOLD,
    LEGACY,
    LEGACY_MODES,
    MODE_NUMBERINGS,
    MODES,
    VEHICLE_AUTOPILOT,
    mavlink,
    mavutil,
    mode_name,
    numbering_of_version,
)

EXTRA_COLUMNS: tuple[str, ...] = ("sonar_m",)
SAMPLE_FIELDS: tuple[str, ...] = COLUMNS + EXTRA_COLUMNS
UNIT_SUFFIXES = ("_deg", "_dps", "_mps", "_nm", "_n", "_m", "_v", "_s")
NAMED_VALUE_MAX = 10  # NAMED_VALUE_FLOAT.name is char[10]
DEG = 180.0 / math.pi
UINT16_MAX = 65535
UINT8_MAX = 255
REBOOT_STEP_BACK_MS = 1000  # a boot clock this far behind its last reading: the vehicle rebooted
NO_ORIGIN = "no_origin"  # a sample's key (not a column) while `needs_origin`, for the station's warning
OTHER_MODE_PREFIX = "other:"  # the mode of a vehicle that is not an airship autopilot of ours
MODE_TEXT_MAX = 32  # the samples' mode column is String(32)
GPS_FIX_2D = 2  # GPS_RAW_INT.fix_type: at least a 2D fix
MAGIC_V1, MAGIC_V2 = 0xFE, 0xFD


def frame_header(frame: bytes | bytearray) -> tuple[int, int, int] | None:
    """(seq, system, component) of a raw MAVLink 1 or 2 frame, None when it is not one."""
    if len(frame) >= 7 and frame[0] == MAGIC_V2:
        return frame[4], frame[5], frame[6]
    if len(frame) >= 6 and frame[0] == MAGIC_V1:
        return frame[2], frame[3], frame[4]
    return None


def is_our_airship(msg: Any) -> bool:
    """Whether a HEARTBEAT is an airship autopilot of this project's kind."""
    return msg.type == mavlink.MAV_TYPE_AIRSHIP and msg.autopilot == VEHICLE_AUTOPILOT


def named_value_name(column: str) -> str:
    """A column's NAMED_VALUE_FLOAT name: the column name without its unit suffix."""
    for suffix in UNIT_SUFFIXES:
        if column.endswith(suffix):
            return column[: -len(suffix)]
    return column


# The columns no standard message carries, sent as NAMED_VALUE_FLOAT.
NAMED_VALUE_COLUMNS: dict[str, str] = {named_value_name(c): c for c in (
    "roll_d_deg", "pitch_d_deg", "yaw_d_deg", "u_d_mps", "height_d_m", "yaw_rate_d_dps",
    "fx_thrust_n", "fz_thrust_n", "mx_thrust_nm", "my_thrust_nm", "mz_thrust_nm",
    "airspeed_mps", "xtrack_m", "vtrack_m", "wp_index",
)}


SERVO_RAW_FIELDS = tuple((f"servo{i}_raw", f"servo{i}_cmd_deg") for i in THRUSTERS)
ACTUATOR_COLUMNS: tuple[str, ...] = (
    *(f"thrust{i}_cmd_n" for i in THRUSTERS), *(f"thrust{i}_n" for i in THRUSTERS),
    *(f"servo{i}_deg" for i in THRUSTERS))  # ACTUATOR_OUTPUT_STATUS.actuator[0:12]
ACTUATOR_MASK = (1 << len(ACTUATOR_COLUMNS)) - 1


def body_velocity(roll: float, pitch: float, yaw: float,
                  vn: float, ve: float, vd: float) -> tuple[float, float, float]:
    """(u, v, w) = R_i->b (vn, ve, vd), eq 2.1 (Z-Y-X Euler angles in rad).

    The same matrix as sim.frames.rotation_ned_to_body, written out in plain floats: the
    decoder needs it for every LOCAL_POSITION_NED (50 Hz) and numpy costs 20 us a call."""
    sf, cf = math.sin(roll), math.cos(roll)
    st, ct = math.sin(pitch), math.cos(pitch)
    sp, cp = math.sin(yaw), math.cos(yaw)
    horizontal = cp * vn + sp * ve  # along the heading
    lateral = -sp * vn + cp * ve    # to the right of the heading
    u = ct * horizontal - st * vd
    v = cf * lateral + sf * (st * horizontal + ct * vd)
    w = -sf * lateral + cf * (st * horizontal + ct * vd)
    return u, v, w


def servo_deg_from_pwm(pulse_us: int) -> float:
    """Servo angle in deg from its pulse width, eq 4.1: alpha = 100 (PW - 0.6) - 90, PW in ms."""
    return 100.0 * (pulse_us * 1e-3 - 0.6) - 90.0


def servo_pwm_from_deg(angle_deg: float) -> int:
    """Pulse width in us for a servo angle, the inverse of eq 4.1 (see servo_deg_from_pwm)."""
    return int(round(((angle_deg + 90.0) / 100.0 + 0.6) * 1e3))


@dataclass
class LinkCounters:
    """What arrived on the link, frame by frame; every frame lands in exactly one of the first
    eight counters (messages = decoded + ignored + other_system + before_vehicle)."""

    decoded: int = 0        # the vehicle's messages that updated the sample (HEARTBEAT included)
    ignored: int = 0        # the vehicle's messages of the dialect this decoder does not use
    other_system: int = 0   # well-formed frames from any other system (GCSs, other vehicles)
    before_vehicle: int = 0  # well-formed frames heard before the vehicle's first HEARTBEAT
    unknown: int = 0        # well-formed frames whose message id is not in the dialect
    bad_crc: int = 0        # frames whose checksum does not match
    bad_signature: int = 0  # frames rejected by MAVLink 2 signing (unsigned or wrongly signed)
    bad_data: int = 0       # other framing errors: runs of non-MAVLink bytes, bad lengths or flags
    drops: int = 0          # frames missing from the vehicle's sequence numbers (gaps forward)
    reboots: int = 0        # the vehicle's boot clock (ATTITUDE.time_boot_ms) started again
    messages: int = 0       # well-formed frames of the dialect, from anyone
    heartbeats: int = 0     # the vehicle's HEARTBEATs
    samples: int = 0        # samples handed out
    vehicle_unknown: int = 0  # of `unknown`, the vehicle's frames in their place in its sequence (no drop)

    def as_dict(self) -> dict[str, int]:
        return asdict(self)


def classify_bad_data(reason: str) -> str:
    """The LinkCounters field for a pymavlink BAD_DATA reason."""
    lowered = reason.lower()
    if "crc" in lowered:
        return "bad_crc"
    if "signature" in lowered:
        return "bad_signature"
    return "bad_data"


class SampleDecoder:
    """Decode one vehicle's MAVLink messages into flight-log samples.

    `vehicle_system`: the vehicle's system id; None locks onto the first HEARTBEAT from a
    non-GCS system. `origin`: (lat_deg, lon_deg, alt_m) of the local NED frame, needed only for
    vehicles that send GLOBAL_POSITION_INT without LOCAL_POSITION_NED. `mode_numbering`: the
    numbering of an airship of ours (dialect.MODE_NUMBERINGS); None: by its AUTOPILOT_VERSION.
    """

    def __init__(self, *, vehicle_system: int | None = None,
                 origin: tuple[float, float, float] | None = None,
                 frame_message: int = mavlink.MAVLINK_MSG_ID_ATTITUDE, mode_numbering: str | None = None) -> None:
        if mode_numbering is not None and mode_numbering not in MODE_NUMBERINGS:
            raise ValueError(f"mode_numbering: expected one of {', '.join(MODE_NUMBERINGS)}, got {mode_numbering!r}")
        self.vehicle_system = vehicle_system
        self.vehicle_component: int | None = None  # the autopilot's, from its first HEARTBEAT
        self.origin = origin
        self.origin_source: str | None = None if origin is None else "configured"  # or home, first_fix
        self.frame_message = frame_message
        self.counters = LinkCounters()
        self.sample: dict[str, Any] = dict.fromkeys(SAMPLE_FIELDS)
        self.events: list[dict[str, Any]] = []
        self.mission: dict[str, Any] = {"home": None, "current_seq": None, "reached_seq": None, "reached": 0}
        self.modes: dict[str, Any] = {"numbering": mode_numbering or BLIMP, "by": "configured" if mode_numbering
                                      else None, "custom_mode": None, "name": None, "standard_mode": None,
                                      "intended_custom_mode": None, "holding": False, "available": {}}
        self._operating_mode: str | None = None  # of our airship: the mode it was in before a HOLD
        self._last_seq: dict[int, int] = {}
        self._unknown_seqs: dict[int, set[int]] = {}  # component -> seqs of unknown ids since its last
        self._have_local_position = False
        self._global_seen = False  # a GLOBAL_POSITION_INT of the vehicle has arrived
        self._motor_from_battery_status = False
        self._boot_ms: int | None = None  # the vehicle's last ATTITUDE.time_boot_ms
        self._handlers: dict[int, Callable[[Any], None]] = {
            mavlink.MAVLINK_MSG_ID_HEARTBEAT: self._heartbeat,
            mavlink.MAVLINK_MSG_ID_SYS_STATUS: self._sys_status,
            mavlink.MAVLINK_MSG_ID_BATTERY_STATUS: self._battery_status,
            mavlink.MAVLINK_MSG_ID_ATTITUDE: self._attitude,
            mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: self._local_position,
            mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: self._global_position,
            mavlink.MAVLINK_MSG_ID_GPS_RAW_INT: self._gps_raw,
            mavlink.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: self._servo_output,
            mavlink.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS: self._actuator_output,
            mavlink.MAVLINK_MSG_ID_DISTANCE_SENSOR: self._distance_sensor,
            mavlink.MAVLINK_MSG_ID_WIND_COV: self._wind_cov,
            mavlink.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT: self._named_value,
            mavlink.MAVLINK_MSG_ID_STATUSTEXT: self._statustext,
            mavlink.MAVLINK_MSG_ID_HOME_POSITION: self._home_position,
            mavlink.MAVLINK_MSG_ID_MISSION_CURRENT: self._mission_current,
            mavlink.MAVLINK_MSG_ID_MISSION_ITEM_REACHED: self._mission_item_reached,
            mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION: self._autopilot_version,
            mavlink.MAVLINK_MSG_ID_CURRENT_MODE: self._current_mode,
            mavlink.MAVLINK_MSG_ID_AVAILABLE_MODES: self._available_modes,
        }

    @property
    def mode_numbering(self) -> str:
        """The numbering of our airship's custom_mode (dialect.MODE_NUMBERINGS), for commanding it."""
        return self.modes["numbering"]

    @property
    def needs_origin(self) -> bool:
        """GLOBAL_POSITION_INT arrives but gives no position: no origin yet and no LOCAL_POSITION_NED
        (the station warns)."""
        return self._global_seen and self.origin is None and not self._have_local_position

    # -- accounting --------------------------------------------------------------------
    def feed(self, msg: Any) -> dict[str, Any] | None:
        """Account for one parsed message; return a sample when it is the vehicle's frame message."""
        header = msg._header
        msg_id = header.msgId
        counters = self.counters
        if msg_id < 0:
            if msg_id == mavlink.MAVLINK_MSG_ID_BAD_DATA:
                field = classify_bad_data(msg.reason)
                setattr(counters, field, getattr(counters, field) + 1)
                return None
            counters.unknown += 1  # a well-formed frame of an id outside the dialect: its seq counts
            header = frame_header(msg.get_msgbuf())
            if header is not None and header[1] == self.vehicle_system:  # fills its place (_track_seq)
                self._unknown_seqs.setdefault(header[2], set()).add(header[0])
            return None
        counters.messages += 1
        system = header.srcSystem
        if system != self.vehicle_system:
            if self.vehicle_system is not None:
                counters.other_system += 1
                return None
            if msg_id != mavlink.MAVLINK_MSG_ID_HEARTBEAT or msg.type == mavlink.MAV_TYPE_GCS:
                counters.before_vehicle += 1
                return None
            self.vehicle_system = system
        component = header.srcComponent
        self._track_seq(component, header.seq)
        handler = self._handlers.get(msg_id)
        if msg_id == mavlink.MAVLINK_MSG_ID_HEARTBEAT and not self._autopilot_heartbeat(msg, component):
            handler = None  # a camera's or a gimbal's: not the vehicle's mode, nor its link
        if handler is None:
            counters.ignored += 1
            return None
        counters.decoded += 1
        handler(msg)
        if msg_id != self.frame_message:
            return None
        counters.samples += 1
        return self.sample.copy()

    def _track_seq(self, component: int, seq: int) -> None:
        """A checked frame's seq: the ones between it and the last are drops, unless a frame of an
        id outside the dialect (no CRC pymavlink can check: only its place here is trusted) came
        with that seq in between."""
        last = self._last_seq.get(component)
        unknown = self._unknown_seqs.pop(component, None)
        if last is not None and (gap := (seq - last - 1) & 0xFF) < 128:
            if unknown:
                arrived = sum(1 for k in range(1, gap + 1) if (last + k) & 0xFF in unknown)
                self.counters.vehicle_unknown += arrived
                gap -= arrived
            self.counters.drops += gap  # a step back (a duplicate, a frame overtaken) drops none
        self._last_seq[component] = seq

    def _autopilot_heartbeat(self, msg: Any, component: int) -> bool:
        """Whether a HEARTBEAT of the vehicle's system is its autopilot's: the component of the
        first one that names an autopilot (other components send MAV_AUTOPILOT_INVALID)."""
        if self.vehicle_component is None and msg.autopilot != mavlink.MAV_AUTOPILOT_INVALID:
            self.vehicle_component = component
        return component == self.vehicle_component

    def drain_events(self) -> list[dict[str, Any]]:
        """Events since the last call (mode changes, reboots, STATUSTEXT), oldest first."""
        events, self.events = self.events, []
        return events

    # -- handlers ------------------------------------------------------------------------
    def vehicle_mode(self, msg: Any) -> str:
        """The mode of the vehicle's HEARTBEAT (see the module docstring)."""
        modes = self.modes
        custom_mode = msg.custom_mode
        if modes["custom_mode"] != custom_mode:  # CURRENT_MODE's name and standard mode were another mode's
            modes["standard_mode"], modes["intended_custom_mode"] = None, None
        modes["custom_mode"] = custom_mode
        modes["name"] = modes["available"].get(custom_mode)
        if not is_our_airship(msg):
            name = mavutil.mode_string_v10(msg)  # what other ground stations show, or Mode(N) when unnamed
            if name.startswith("Mode(") and modes["name"]:
                name = modes["name"]
            return (OTHER_MODE_PREFIX + name)[:MODE_TEXT_MAX]
        if modes["by"] is None and custom_mode in LEGACY_MODES and custom_mode not in MODES:
            modes["numbering"], modes["by"] = LEGACY, "custom_mode"  # only an older vehicle sends it
        mode = mode_name(custom_mode, modes["numbering"])
        modes["holding"] = mode == HOLD
        if mode == HOLD:
            intended = modes["intended_custom_mode"]
            return MODES.get(intended) or self._operating_mode or HOLD
        self._operating_mode = mode
        return mode

    def _heartbeat(self, msg: Any) -> None:
        self.counters.heartbeats += 1
        mode = self.vehicle_mode(msg)
        old = self.sample["mode"]
        if mode != old:
            self.sample["mode"] = mode
            self.events.append({"type": "mode", "old": old, "new": mode})

    def _sys_status(self, msg: Any) -> None:
        if not self._motor_from_battery_status and msg.voltage_battery != UINT16_MAX:
            self.sample["battery_motor_v"] = msg.voltage_battery * 1e-3

    def _battery_status(self, msg: Any) -> None:
        millivolts = [v for v in msg.voltages if v != UINT16_MAX]
        volts = sum(millivolts) * 1e-3 if millivolts else None
        if msg.battery_function == mavlink.MAV_BATTERY_FUNCTION_PROPULSION:
            self._motor_from_battery_status = True
            self.sample["battery_motor_v"] = volts
        elif msg.battery_function == mavlink.MAV_BATTERY_FUNCTION_AVIONICS:
            self.sample["battery_cpu_v"] = volts

    def _attitude(self, msg: Any) -> None:
        boot_ms = msg.time_boot_ms
        if self._boot_ms is not None and boot_ms + REBOOT_STEP_BACK_MS < self._boot_ms:
            self.counters.reboots += 1
            self.events.append({"type": "reboot", "uptime_s": boot_ms * 1e-3,
                                "before_s": self._boot_ms * 1e-3})
        self._boot_ms = boot_ms
        s = self.sample
        s["roll_deg"] = msg.roll * DEG
        s["pitch_deg"] = msg.pitch * DEG
        s["yaw_deg"] = msg.yaw * DEG
        s["p_dps"] = msg.rollspeed * DEG
        s["q_dps"] = msg.pitchspeed * DEG
        s["r_dps"] = msg.yawspeed * DEG

    def _local_position(self, msg: Any) -> None:
        self._have_local_position = True
        self._set_position(msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz)

    def _global_position(self, msg: Any) -> None:
        self._global_seen = True
        if self._have_local_position or self.origin is None or (msg.lat == 0 and msg.lon == 0):
            return
        lat0, lon0, alt0 = self.origin
        north, east, _ = pymap3d.geodetic2ned(msg.lat * 1e-7, msg.lon * 1e-7, alt0, lat0, lon0, alt0)
        self._set_position(north, east, -msg.relative_alt * 1e-3,
                           msg.vx * 1e-2, msg.vy * 1e-2, msg.vz * 1e-2)

    def _set_position(self, north: float, east: float, down: float,
                      vn: float, ve: float, vd: float) -> None:
        s = self.sample
        s["north_m"], s["east_m"], s["down_m"], s["height_m"] = north, east, down, -down
        s["vn_mps"], s["ve_mps"], s["vd_mps"] = vn, ve, vd
        if s["roll_deg"] is not None:
            s["u_mps"], s["v_mps"], s["w_mps"] = body_velocity(
                s["roll_deg"] / DEG, s["pitch_deg"] / DEG, s["yaw_deg"] / DEG, vn, ve, vd)

    def _set_origin(self, lat_e7: int, lon_e7: int, alt_mm: int, source: str) -> None:
        if self.origin is not None or (lat_e7 == 0 and lon_e7 == 0):
            return
        self.origin = (lat_e7 * 1e-7, lon_e7 * 1e-7, alt_mm * 1e-3)
        self.origin_source = source
        self.events.append({"type": "origin", "source": source, "lat_deg": self.origin[0],
                            "lon_deg": self.origin[1], "alt_m": self.origin[2]})

    def _home_position(self, msg: Any) -> None:
        self._set_origin(msg.latitude, msg.longitude, msg.altitude, "home")
        self.mission["home"] = [msg.latitude * 1e-7, msg.longitude * 1e-7, msg.altitude * 1e-3]

    def _mission_current(self, msg: Any) -> None:
        self.mission["current_seq"] = msg.seq

    def _mission_item_reached(self, msg: Any) -> None:
        self.mission["reached_seq"] = msg.seq
        self.mission["reached"] += 1

    def _autopilot_version(self, msg: Any) -> None:
        if self.modes["by"] in (None, "custom_mode"):
            self.modes["numbering"], self.modes["by"] = numbering_of_version(msg.flight_sw_version), "version"

    def _current_mode(self, msg: Any) -> None:
        modes = self.modes
        modes["custom_mode"], modes["standard_mode"] = msg.custom_mode, msg.standard_mode
        modes["intended_custom_mode"] = msg.intended_custom_mode or None  # 0: unknown
        modes["name"] = modes["available"].get(msg.custom_mode)

    def _available_modes(self, msg: Any) -> None:
        self.modes["available"][msg.custom_mode] = msg.mode_name or None
        if msg.custom_mode == self.modes["custom_mode"]:
            self.modes["name"] = msg.mode_name or None

    def _gps_raw(self, msg: Any) -> None:
        if self.origin is None and msg.fix_type >= GPS_FIX_2D:
            self._set_origin(msg.lat, msg.lon, msg.alt, "first_fix")
        sats = msg.satellites_visible
        self.sample["gps_sats"] = None if sats == UINT8_MAX else sats

    def _servo_output(self, msg: Any) -> None:
        s = self.sample
        for field, column in SERVO_RAW_FIELDS:
            pulse = getattr(msg, field)
            s[column] = servo_deg_from_pwm(pulse) if pulse else None

    def _actuator_output(self, msg: Any) -> None:
        s, values, active = self.sample, msg.actuator, msg.active
        if active & ACTUATOR_MASK == ACTUATOR_MASK:
            s.update(zip(ACTUATOR_COLUMNS, values))
            return
        for index, column in enumerate(ACTUATOR_COLUMNS):
            s[column] = values[index] if active >> index & 1 else None

    def _distance_sensor(self, msg: Any) -> None:
        if msg.orientation != mavlink.MAV_SENSOR_ROTATION_PITCH_270:
            return
        valid = msg.min_distance <= msg.current_distance <= msg.max_distance
        self.sample["sonar_m"] = msg.current_distance * 1e-2 if valid else None

    def _wind_cov(self, msg: Any) -> None:
        s = self.sample
        s["wind_n_mps"], s["wind_e_mps"], s["wind_d_mps"] = (
            None if math.isnan(x) else x for x in (msg.wind_x, msg.wind_y, msg.wind_z))

    def _named_value(self, msg: Any) -> None:
        column = NAMED_VALUE_COLUMNS.get(msg.name)
        if column is None:
            return
        value = msg.value
        if math.isnan(value):
            self.sample[column] = None
        else:
            self.sample[column] = int(value) if column in INTEGER_COLUMNS else value

    def _statustext(self, msg: Any) -> None:
        self.events.append({"type": "statustext", "severity": msg.severity, "text": msg.text})
