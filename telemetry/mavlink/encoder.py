"""Flight-log samples -> the MAVLink telemetry a vehicle streams (the inverse of decoder.py).

`TelemetryStreamer` is what the simulated vehicle (SITL) sends each 50 Hz tick: each message at
its own rate (DEFAULT_RATES_HZ, changed by MAV_CMD_SET_MESSAGE_INTERVAL), with ATTITUDE, the
frame message that closes a sample on the receiving side, last in the tick. HEARTBEAT's custom_mode
is the sample's mode (dialect.MODES), HOLD while the sample says `holding`; CURRENT_MODE (at
0.5 Hz, as its definition asks, and in the tick the mode changes) adds the commanded mode as its
intended_custom_mode. SYS_STATUS's MAV_SYS_STATUS_GEOFENCE bit is present and enabled while the
sample says GEOFENCE_LOADED, healthy unless it says GEOFENCE_BREACHED. `available_modes` builds
the AVAILABLE_MODES answer.
"""

from __future__ import annotations

import math
from typing import Any, Iterator

import pymap3d

from telemetry.columns import THRUSTERS
from telemetry.mavlink.decoder import ACTUATOR_COLUMNS, NAMED_VALUE_COLUMNS, servo_pwm_from_deg
from telemetry.mavlink.dialect import HOLD, HOLD_MODE, MODE_LABELS, STANDARD_MODES, mavlink, mode_number

GEOFENCE_LOADED = "geofence_loaded"  # a sample's key (not a column): the vehicle has a fence
GEOFENCE_BREACHED = "geofence_breached"  # a sample's key: its guidance holds after a breach of it
RAD = math.pi / 180.0
SONAR_MAX_CM = 600  # the thesis' sonar: about 6 m over grass (sec 4.1)
NAN = float("nan")
NO_VOLTAGE = 65535
STATUSTEXT_CHUNK = 50  # STATUSTEXT.text is char[50]
STATUSTEXT_MAX = 300  # a longer text is cut here (6 chunks)

M = mavlink
DEFAULT_RATES_HZ: dict[int, float] = {
    M.MAVLINK_MSG_ID_CURRENT_MODE: 0.5,  # and in the tick the mode changes
    M.MAVLINK_MSG_ID_HEARTBEAT: 1.0,
    M.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    M.MAVLINK_MSG_ID_BATTERY_STATUS: 1.0,
    M.MAVLINK_MSG_ID_HOME_POSITION: 1.0,
    M.MAVLINK_MSG_ID_MISSION_CURRENT: 1.0,  # in the waypoint mode only
    M.MAVLINK_MSG_ID_GPS_RAW_INT: 5.0,
    M.MAVLINK_MSG_ID_WIND_COV: 5.0,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 10.0,
    M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: 10.0,
    M.MAVLINK_MSG_ID_DISTANCE_SENSOR: 10.0,
    M.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT: 10.0,
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 50.0,
    M.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS: 50.0,
    M.MAVLINK_MSG_ID_ATTITUDE: 50.0,  # the frame message: keep it last
}


# MAV_MODE_PROPERTY of a mode in AVAILABLE_MODES (the others: none)
MODE_PROPERTIES = {"manual": M.MAV_MODE_PROPERTY_ADVANCED, "frozen": M.MAV_MODE_PROPERTY_ADVANCED,
                   HOLD: M.MAV_MODE_PROPERTY_NOT_USER_SELECTABLE}


def available_modes(modes: list[str], index: int = 0) -> list[Any]:
    """AVAILABLE_MODES for these modes (operating modes and HOLD), each with its custom_mode, its
    MAV_STANDARD_MODE where one fits and its own name: all of them (index 0) or the one of this
    1-based index (none when out of range)."""
    chosen = range(1, len(modes) + 1) if index == 0 else [index] if 1 <= index <= len(modes) else []
    return [M.MAVLink_available_modes_message(
        len(modes), i, STANDARD_MODES.get(modes[i - 1], M.MAV_STANDARD_MODE_NON_STANDARD),
        HOLD_MODE if modes[i - 1] == HOLD else mode_number(modes[i - 1]), MODE_PROPERTIES.get(modes[i - 1], 0),
        MODE_LABELS[modes[i - 1]].encode()) for i in chosen]


def statustexts(severity: int, text: str, text_id: int) -> list[Any]:
    """STATUSTEXT of a text: one message when it fits in 50 bytes, else MAVLink 2's chunks of it (id
    `text_id` 1-65535, chunk_seq 0, 1, ..., the last one shorter than 50 bytes) up to STATUSTEXT_MAX bytes."""
    data = text.encode()[:STATUSTEXT_MAX]
    if len(data) <= STATUSTEXT_CHUNK:
        return [M.MAVLink_statustext_message(severity, data)]
    chunks = [data[i:i + STATUSTEXT_CHUNK] for i in range(0, len(data), STATUSTEXT_CHUNK)]
    if len(chunks[-1]) == STATUSTEXT_CHUNK:
        chunks.append(b"")  # the end of a text of whole chunks
    return [M.MAVLink_statustext_message(severity, chunk, text_id, n) for n, chunk in enumerate(chunks)]


def mode_state(sample: dict[str, Any]) -> tuple[str, int, int]:
    """(the mode flown, its custom_mode, the commanded mode's custom_mode) of a sample: the flown one
    is HOLD while the sample says `holding`."""
    mode = sample.get("mode") or "idle"
    commanded = mode_number(mode)
    return (HOLD, HOLD_MODE, commanded) if sample.get("holding") else (mode, commanded, commanded)


def _value(sample: dict[str, Any], key: str, default: float = 0.0) -> float:
    value = sample.get(key)
    return default if value is None else float(value)


class TelemetryStreamer:
    """Turn one sample per tick into the messages due at that tick.

    `origin` is the geodetic (lat_deg, lon_deg, alt_m) of the local NED frame, for
    GLOBAL_POSITION_INT and GPS_RAW_INT. `gps_sats` is reported when the sample has none.
    """

    def __init__(self, *, origin: tuple[float, float, float], tick_hz: float = 50.0,
                 gps_sats: int = 12) -> None:
        self.origin = origin
        self.tick_hz = tick_hz
        self.gps_sats = gps_sats
        self.mission_seqs: list[int] = []  # per waypoint, the seq of the mission item it came from
        self._mode_state: tuple[str, int, int] | None = None  # the last tick's, for CURRENT_MODE on a change
        self._periods: dict[int, int] = {}
        for msg_id, rate in DEFAULT_RATES_HZ.items():
            self._periods[msg_id] = self._ticks(rate)
        self._builders = {
            M.MAVLINK_MSG_ID_CURRENT_MODE: lambda sample, time_ms: iter((self.current_mode(sample),)),
            M.MAVLINK_MSG_ID_HEARTBEAT: self._heartbeat,
            M.MAVLINK_MSG_ID_SYS_STATUS: self._sys_status,
            M.MAVLINK_MSG_ID_BATTERY_STATUS: self._battery_status,
            M.MAVLINK_MSG_ID_HOME_POSITION: lambda sample, time_ms: iter((self.home_position(time_ms),)),
            M.MAVLINK_MSG_ID_MISSION_CURRENT: self._mission_current,
            M.MAVLINK_MSG_ID_GPS_RAW_INT: self._gps_raw,
            M.MAVLINK_MSG_ID_WIND_COV: self._wind_cov,
            M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: self._global_position,
            M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: self._servo_output,
            M.MAVLINK_MSG_ID_DISTANCE_SENSOR: self._distance_sensor,
            M.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT: self._named_values,
            M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: self._local_position,
            M.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS: self._actuator_output,
            M.MAVLINK_MSG_ID_ATTITUDE: self._attitude,
        }

    def _ticks(self, rate_hz: float) -> int:
        return max(1, round(self.tick_hz / rate_hz)) if rate_hz > 0 else 0

    def set_interval(self, msg_id: int, interval_us: float) -> bool:
        """MAV_CMD_SET_MESSAGE_INTERVAL: -1 stops the message, 0 restores its default rate.
        Returns False for a message this vehicle does not stream."""
        if msg_id not in DEFAULT_RATES_HZ:
            return False
        if interval_us < 0:
            self._periods[msg_id] = 0
        elif interval_us == 0:
            self._periods[msg_id] = self._ticks(DEFAULT_RATES_HZ[msg_id])
        else:
            self._periods[msg_id] = self._ticks(1e6 / interval_us)
        return True

    def interval_us(self, msg_id: int) -> float:
        """The current interval of a streamed message in us (-1: stopped, 0: not streamed)."""
        period = self._periods.get(msg_id)
        if period is None:
            return 0.0
        return -1.0 if period == 0 else period * 1e6 / self.tick_hz

    def messages(self, sample: dict[str, Any], tick: int) -> Iterator[Any]:
        """The messages due at tick number `tick` for this sample, ATTITUDE last."""
        time_ms = int(round(_value(sample, "t_s") * 1e3))
        state = mode_state(sample)
        changed, self._mode_state = self._mode_state is not None and state != self._mode_state, state
        current_period = self._periods[M.MAVLINK_MSG_ID_CURRENT_MODE]
        if changed and current_period and tick % current_period:  # not due anyway in this tick
            yield self.current_mode(sample)
        for msg_id, period in self._periods.items():
            if period and tick % period == 0:
                yield from self._builders[msg_id](sample, time_ms)

    # -- one builder per message ---------------------------------------------------------
    def _heartbeat(self, sample: dict[str, Any], time_ms: int) -> Iterator[Any]:
        mode, custom_mode, _ = mode_state(sample)
        base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if mode != "idle":
            base |= M.MAV_MODE_FLAG_SAFETY_ARMED
        yield M.MAVLink_heartbeat_message(
            M.MAV_TYPE_AIRSHIP, M.MAV_AUTOPILOT_GENERIC, base, custom_mode,
            M.MAV_STATE_ACTIVE if mode != "idle" else M.MAV_STATE_STANDBY, 3)

    def current_mode(self, sample: dict[str, Any]) -> Any:
        """CURRENT_MODE: the mode flown (its MAV_STANDARD_MODE where one fits), the commanded one as
        intended_custom_mode."""
        mode, custom_mode, commanded = mode_state(sample)
        return M.MAVLink_current_mode_message(STANDARD_MODES.get(mode, M.MAV_STANDARD_MODE_NON_STANDARD),
                                              custom_mode, commanded)

    def home_position(self, time_ms: int = 0) -> Any:
        """HOME_POSITION: the origin (the local frame's 0, 0, 0)."""
        lat, lon, alt = self.origin
        return M.MAVLink_home_position_message(int(round(lat * 1e7)), int(round(lon * 1e7)),
                                               int(round(alt * 1e3)), 0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0],
                                               0.0, 0.0, 0.0, time_ms * 1000)

    def _mission_current(self, sample: dict[str, Any], time_ms: int) -> Iterator[Any]:
        index = sample.get("wp_index")
        if index is not None:  # the waypoint flown to, in the waypoint mode
            yield M.MAVLink_mission_current_message(self.mission_seq(int(index)))

    def mission_seq(self, wp_index: int) -> int:
        """The seq of the mission item waypoint `wp_index` came from (the index itself when unknown)."""
        seqs = self.mission_seqs
        return seqs[wp_index] if 0 <= wp_index < len(seqs) else wp_index

    def _sys_status(self, sample: dict[str, Any], time_ms: int) -> Iterator[Any]:
        motor = sample.get("battery_motor_v")
        millivolts = NO_VOLTAGE if motor is None else int(round(motor * 1e3))
        fence = M.MAV_SYS_STATUS_GEOFENCE
        loaded = fence if sample.get(GEOFENCE_LOADED) else 0
        healthy = 0 if sample.get(GEOFENCE_BREACHED) else fence  # MAVProxy and QGC show a breach
        yield M.MAVLink_sys_status_message(loaded, loaded, healthy, 0, millivolts, -1, -1,
                                           0, 0, 0, 0, 0, 0, 0, 0, 0)

    def _battery_status(self, sample: dict[str, Any], time_ms: int) -> Iterator[Any]:
        for index, (key, function) in enumerate((
                ("battery_motor_v", M.MAV_BATTERY_FUNCTION_PROPULSION),
                ("battery_cpu_v", M.MAV_BATTERY_FUNCTION_AVIONICS))):
            volts = sample.get(key)
            if volts is None:
                continue
            cells = [int(round(volts * 1e3))] + [NO_VOLTAGE] * 9
            yield M.MAVLink_battery_status_message(
                index, function, M.MAV_BATTERY_TYPE_LIPO, 32767, cells, -1, -1, -1, -1)

    def _geodetic(self, sample: dict[str, Any]) -> tuple[float, float, float]:
        lat0, lon0, alt0 = self.origin
        return pymap3d.ned2geodetic(_value(sample, "north_m"), _value(sample, "east_m"),
                                    _value(sample, "down_m"), lat0, lon0, alt0)

    def _gps_raw(self, sample: dict[str, Any], time_ms: int) -> Iterator[Any]:
        lat, lon, alt = self._geodetic(sample)
        sats = sample.get("gps_sats")
        speed = math.hypot(_value(sample, "vn_mps"), _value(sample, "ve_mps"))
        course = math.degrees(math.atan2(_value(sample, "ve_mps"), _value(sample, "vn_mps"))) % 360.0
        yield M.MAVLink_gps_raw_int_message(
            time_ms * 1000, M.GPS_FIX_TYPE_RTK_FIXED, int(round(lat * 1e7)), int(round(lon * 1e7)),
            int(round(alt * 1e3)), 10, 10, int(round(speed * 100)), int(round(course * 100)),
            self.gps_sats if sats is None else int(sats))

    def _wind_cov(self, sample: dict[str, Any], time_ms: int) -> Iterator[Any]:
        yield M.MAVLink_wind_cov_message(
            time_ms * 1000, _value(sample, "wind_n_mps", NAN), _value(sample, "wind_e_mps", NAN),
            _value(sample, "wind_d_mps", NAN), NAN, NAN, _value(sample, "height_m"), NAN, NAN)

    def _global_position(self, sample: dict[str, Any], time_ms: int) -> Iterator[Any]:
        lat, lon, alt = self._geodetic(sample)
        yaw = _value(sample, "yaw_deg") % 360.0
        yield M.MAVLink_global_position_int_message(
            time_ms, int(round(lat * 1e7)), int(round(lon * 1e7)), int(round(alt * 1e3)),
            int(round(_value(sample, "height_m") * 1e3)),
            int(round(_value(sample, "vn_mps") * 100)), int(round(_value(sample, "ve_mps") * 100)),
            int(round(_value(sample, "vd_mps") * 100)), int(round(yaw * 100)))

    def _servo_output(self, sample: dict[str, Any], time_ms: int) -> Iterator[Any]:
        pulses = [servo_pwm_from_deg(_value(sample, f"servo{i}_cmd_deg")) for i in THRUSTERS]
        yield M.MAVLink_servo_output_raw_message(time_ms * 1000, 0, *pulses, 0, 0, 0, 0)

    def _distance_sensor(self, sample: dict[str, Any], time_ms: int) -> Iterator[Any]:
        height_cm = int(round(_value(sample, "height_m") * 100))
        distance = min(max(height_cm, 0), SONAR_MAX_CM + 1)
        yield M.MAVLink_distance_sensor_message(
            time_ms, 20, SONAR_MAX_CM, distance, M.MAV_DISTANCE_SENSOR_ULTRASOUND, 0,
            M.MAV_SENSOR_ROTATION_PITCH_270, 0)

    def _named_values(self, sample: dict[str, Any], time_ms: int) -> Iterator[Any]:
        for name, column in NAMED_VALUE_COLUMNS.items():
            if column in sample:
                yield M.MAVLink_named_value_float_message(
                    time_ms, name.encode(), _value(sample, column, NAN))

    def _local_position(self, sample: dict[str, Any], time_ms: int) -> Iterator[Any]:
        yield M.MAVLink_local_position_ned_message(
            time_ms, _value(sample, "north_m"), _value(sample, "east_m"), _value(sample, "down_m"),
            _value(sample, "vn_mps"), _value(sample, "ve_mps"), _value(sample, "vd_mps"))

    def _actuator_output(self, sample: dict[str, Any], time_ms: int) -> Iterator[Any]:
        values = [_value(sample, k) for k in ACTUATOR_COLUMNS] + [0.0] * (32 - len(ACTUATOR_COLUMNS))
        active = sum(1 << n for n, k in enumerate(ACTUATOR_COLUMNS) if sample.get(k) is not None)
        yield M.MAVLink_actuator_output_status_message(time_ms * 1000, active, values)

    def _attitude(self, sample: dict[str, Any], time_ms: int) -> Iterator[Any]:
        yield M.MAVLink_attitude_message(
            time_ms, _value(sample, "roll_deg") * RAD, _value(sample, "pitch_deg") * RAD,
            _value(sample, "yaw_deg") * RAD, _value(sample, "p_dps") * RAD,
            _value(sample, "q_dps") * RAD, _value(sample, "r_dps") * RAD)
