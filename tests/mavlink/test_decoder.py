"""Decoder, encoder, MANUAL_CONTROL scaling and the parameter table, without sockets."""

from __future__ import annotations

import math
import random

import pytest

from control.gains import FILTERS, LOOPS, TERMS, GainSet
from control.guidance import GuidanceConfig
from telemetry.columns import COLUMNS
from telemetry.mavlink.decoder import (
    NAMED_VALUE_COLUMNS,
    NAMED_VALUE_MAX,
    SAMPLE_FIELDS,
    SampleDecoder,
    body_velocity,
    servo_deg_from_pwm,
    servo_pwm_from_deg,
)
from telemetry.mavlink.dialect import mavlink
from telemetry.mavlink.encoder import TelemetryStreamer
from telemetry.mavlink.manual import manual_control_fields, setpoints_from_manual_control
from telemetry.mavlink.params import PARAMS, gains_update, params_from_gains, updates_as_params

ORIGIN = (45.5, -73.6, 30.0)


class _Bytes:
    def __init__(self) -> None:
        self.data = bytearray()

    def write(self, buf: bytes) -> None:
        self.data += buf


def _sender(system: int = 1) -> tuple[mavlink.MAVLink, _Bytes]:
    out = _Bytes()
    return mavlink.MAVLink(out, srcSystem=system, srcComponent=1), out


def _parse(data: bytes) -> list:
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    return parser.parse_buffer(data) or []


def _consistent_sample(rng: random.Random) -> dict:
    sample = {c: rng.uniform(-5, 5) for c in COLUMNS}
    sample.update(mode="waypoint", t_s=3.0, wp_index=2, gps_sats=9, battery_cpu_v=5.1,
                  battery_motor_v=11.8)
    sample["height_m"] = -sample["down_m"] if sample["down_m"] < 0 else 1.0
    sample["down_m"] = -sample["height_m"]
    sample["u_mps"], sample["v_mps"], sample["w_mps"] = body_velocity(
        *(math.radians(sample[k]) for k in ("roll_deg", "pitch_deg", "yaw_deg")),
        sample["vn_mps"], sample["ve_mps"], sample["vd_mps"])
    sample["sonar_m"] = sample["height_m"]
    return sample


def test_every_column_survives_the_round_trip_through_mavlink():
    sample = _consistent_sample(random.Random(3))
    mav, out = _sender()
    streamer = TelemetryStreamer(origin=ORIGIN)
    for tick in range(50):
        for msg in streamer.messages(sample, tick):
            mav.send(msg)
    decoder = SampleDecoder(vehicle_system=1)
    decoded = [s for s in map(decoder.feed, _parse(bytes(out.data))) if s is not None]
    assert len(decoded) == 50 and decoder.counters.samples == 50
    last = decoded[-1]
    for column in SAMPLE_FIELDS:
        if column == "t_s":
            assert last[column] is None  # the runtime stamps samples with its own flight time
        elif column.startswith("servo") and column.endswith("cmd_deg"):
            assert last[column] == pytest.approx(sample[column], abs=0.051)  # 1 us of PWM = 0.1 deg
        elif isinstance(sample[column], float):
            assert last[column] == pytest.approx(sample[column], rel=1e-5, abs=1e-5), column
        else:
            assert last[column] == sample[column], column
    assert decoder.counters.decoded == decoder.counters.messages
    assert decoder.counters.drops == 0


def test_blank_values_travel_as_blank():
    sample = dict.fromkeys(COLUMNS)
    sample.update(mode="idle", t_s=0.0)
    mav, out = _sender()
    for msg in TelemetryStreamer(origin=ORIGIN).messages(sample, 0):
        mav.send(msg)
    decoder = SampleDecoder(vehicle_system=1)
    last = [s for s in map(decoder.feed, _parse(bytes(out.data))) if s is not None][-1]
    for column in ("xtrack_m", "wp_index", "wind_n_mps", "thrust1_n", "battery_cpu_v", "battery_motor_v"):
        assert last[column] is None, column


def test_counters_account_for_every_frame():
    vehicle, vehicle_out = _sender(system=1)
    other, other_out = _sender(system=42)
    for _ in range(10):
        vehicle.send(mavlink.MAVLink_attitude_message(0, 0.1, 0.2, 0.3, 0, 0, 0))
        other.send(mavlink.MAVLink_attitude_message(0, 0, 0, 0, 0, 0, 0))
    vehicle.send(mavlink.MAVLink_vfr_hud_message(1, 1, 0, 0, 0, 0))  # in the dialect, not decoded
    vehicle.seq += 5  # five frames lost on the way
    vehicle.send(mavlink.MAVLink_attitude_message(0, 0, 0, 0, 0, 0, 0))
    loose = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    corrupt = bytearray(mavlink.MAVLink_attitude_message(0, 0.1, 0.2, 0.3, 1, 1, 1).pack(loose))
    corrupt[15] ^= 0xFF  # one flipped payload byte: bad CRC
    unknown = bytearray(mavlink.MAVLink_heartbeat_message(7, 0, 0, 0, 0, 3).pack(loose))
    unknown[7:10] = b"\xfe\x3f\x00"  # message id 16382: not in the dialect
    data = (bytes(vehicle_out.data) + bytes(other_out.data) + b"\x00garbage\x01" + bytes(corrupt)
            + bytes(unknown))
    decoder = SampleDecoder(vehicle_system=1)
    for msg in _parse(data):
        decoder.feed(msg)
    c = decoder.counters
    assert (c.decoded, c.ignored, c.other_system, c.drops) == (11, 1, 10, 5)
    assert (c.bad_crc, c.bad_data, c.unknown) == (1, 1, 1)
    assert c.messages == c.decoded + c.ignored + c.other_system + c.before_vehicle
    assert c.samples == 11


def test_decoder_locks_onto_the_first_vehicle_heartbeat():
    gcs, gcs_out = _sender(system=255)
    gcs.send(mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS, 8, 0, 0, 0, 3))
    vehicle, vehicle_out = _sender(system=7)
    vehicle.send(mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_AIRSHIP, 0, 0, 2, 4, 3))
    decoder = SampleDecoder()
    for msg in _parse(bytes(gcs_out.data) + bytes(vehicle_out.data)):
        decoder.feed(msg)
    assert decoder.vehicle_system == 7
    assert decoder.sample["mode"] == "closed_loop"
    assert decoder.drain_events() == [{"type": "mode", "old": None, "new": "closed_loop"}]


def test_frames_before_the_vehicles_first_heartbeat_are_not_another_systems():
    vehicle, out = _sender(system=7)
    for _ in range(3):
        vehicle.send(mavlink.MAVLink_attitude_message(0, 0, 0, 0, 0, 0, 0))
    vehicle.send(mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_AIRSHIP, 0, 0, 2, 4, 3))
    vehicle.send(mavlink.MAVLink_attitude_message(20, 0, 0, 0, 0, 0, 0))
    decoder = SampleDecoder()
    for msg in _parse(bytes(out.data)):
        decoder.feed(msg)
    c = decoder.counters
    assert (c.before_vehicle, c.other_system, c.decoded, c.samples) == (3, 0, 2, 1)


def test_a_boot_clock_going_back_is_a_reboot_and_an_overtaken_frame_is_not():
    vehicle, out = _sender(system=1)
    for boot_ms in (40_000, 40_020, 39_980, 40_040, 120, 140):  # an old frame, then a reboot
        vehicle.send(mavlink.MAVLink_attitude_message(boot_ms, 0, 0, 0, 0, 0, 0))
    decoder = SampleDecoder(vehicle_system=1)
    for msg in _parse(bytes(out.data)):
        decoder.feed(msg)
    assert decoder.counters.reboots == 1
    assert decoder.drain_events() == [{"type": "reboot", "uptime_s": 0.12, "before_s": 40.04}]


def test_only_the_autopilots_heartbeat_sets_the_mode():
    """A gimbal's or a camera's HEARTBEAT on the vehicle's system (MAV_AUTOPILOT_INVALID, its
    own component) is not the vehicle's: it neither changes the mode nor keeps the link up."""
    vehicle, vehicle_out = _sender(system=7)
    gimbal = mavlink.MAVLink(vehicle_out, srcSystem=7, srcComponent=154)
    vehicle.send(mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_AIRSHIP, 0, 0, 2, 4, 3))
    gimbal.send(mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GIMBAL, 8, 0, 0, 4, 3))
    decoder = SampleDecoder()
    for msg in _parse(bytes(vehicle_out.data)):
        decoder.feed(msg)
    assert decoder.sample["mode"] == "closed_loop" and decoder.counters.heartbeats == 1
    assert decoder.vehicle_component == 1 and decoder.counters.ignored == 1


def test_duplicated_and_overtaken_frames_are_not_counted_as_drops():
    vehicle, out = _sender(system=1)
    for _ in range(3):
        vehicle.send(mavlink.MAVLink_attitude_message(0, 0, 0, 0, 0, 0, 0))
    frames = _parse(bytes(out.data))
    decoder = SampleDecoder(vehicle_system=1)
    for msg in [frames[0], frames[0], frames[2], frames[1]]:  # a duplicate, then two swapped
        decoder.feed(msg)
    assert decoder.counters.drops == 1  # the gap 0 -> 2; the steps back count none


def test_named_value_names_fit_and_name_columns():
    assert all(len(name) <= NAMED_VALUE_MAX for name in NAMED_VALUE_COLUMNS)
    assert set(NAMED_VALUE_COLUMNS.values()) <= set(COLUMNS)
    assert NAMED_VALUE_COLUMNS["height_d"] == "height_d_m"


def test_servo_pulse_width_is_eq_4_1():
    assert servo_deg_from_pwm(600) == pytest.approx(-90.0)
    assert servo_deg_from_pwm(1500) == pytest.approx(0.0)
    assert servo_deg_from_pwm(2400) == pytest.approx(90.0)
    assert servo_pwm_from_deg(45.0) == 1950


def test_body_velocity_turns_ned_into_the_body_frame():
    assert body_velocity(0, 0, math.pi / 2, 0.0, 1.0, 0.0) == pytest.approx((1.0, 0.0, 0.0), abs=1e-12)
    u, v, w = body_velocity(0.0, math.radians(30), 0.0, 1.0, 0.0, 0.0)
    assert (u, v, w) == pytest.approx((math.cos(math.radians(30)), 0.0, math.sin(math.radians(30))))


@pytest.mark.parametrize("setpoints", [
    {"yaw_deg": 30.0, "u_mps": 1.0, "height_m": 5.0},
    {"yaw_deg": -179.0, "u_mps": -2.0, "height_m": 0.0, "roll_deg": 5.0, "pitch_deg": -10.0},
    {"height_m": 12.5},
])
def test_manual_control_carries_the_joystick_setpoints(setpoints):
    fields = manual_control_fields(setpoints)
    msg = mavlink.MAVLink_manual_control_message(1, fields["x"], fields["y"], fields["z"], fields["r"],
                                                 0, 0, fields["enabled_extensions"], fields["s"])
    back = setpoints_from_manual_control(msg)
    assert set(back) == set(setpoints)
    for key, value in setpoints.items():
        assert back[key] == pytest.approx(value, abs=0.2), key


def test_manual_control_names_an_unknown_setpoint():
    with pytest.raises(ValueError, match="warp"):
        manual_control_fields({"warp": 9})


def test_every_gain_has_a_parameter_and_back():
    gains = GainSet.preset().as_dict()
    params = params_from_gains(gains)
    assert len(params) == len(LOOPS) * len(TERMS) + len(FILTERS)
    everything = params_from_gains({**gains, "guidance": GuidanceConfig().model_dump()})
    assert len(everything) == len(PARAMS) and everything["HLC_LAW"] == 0.0
    assert all(len(name) <= 16 for name in params)
    assert params["LLC_HGT_P"] == gains["height"]["P"]
    assert gains_update("LLC_HGT_P", 0.5) == {"height": {"P": 0.5}}
    assert updates_as_params({"height": {"P": 0.5}, "filters": {"height_hz": 2.0}}) == {
        "LLC_HGT_P": 0.5, "FLT_HGT_HZ": 2.0}
    assert gains_update("HLC_LAW", 1) == {"guidance": {"law": "ghost"}}
    with pytest.raises(ValueError, match="HLC_LAW"):
        gains_update("HLC_LAW", 0.5)
    with pytest.raises(ValueError, match="LLC_NOPE"):
        gains_update("LLC_NOPE", 1.0)
    with pytest.raises(ValueError, match="LLC_HGT_P"):
        gains_update("LLC_HGT_P", float("nan"))
