"""The ground station's MavlinkLink against a real VehicleEndpoint over UDP on 127.0.0.1."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

from telemetry.mavlink.dialect import mavlink
from telemetry.mavlink.link import LINK_TIMEOUT_S, MANUAL_HOLD_S, LinkError, MavlinkLink, signing_key
from telemetry.mavlink.mission import MissionError, MissionItem, item_waypoint, waypoint_items
from telemetry.mavlink.params import PARAMS
from tests.waiting import wait_until

from .conftest import ORIGIN, FakeClock, StandInVehicle

WAYPOINTS = [[0.0, 0.0, -3.0], [20.0, 0.0, -3.0], [20.0, 15.0, -5.0]]


def _linked(udp_pair, tmp_path, clock=None):
    vehicle_url, gcs_url = udp_pair
    samples, events = [], []
    options = {} if clock is None else {"clock": clock}
    link = MavlinkLink(gcs_url, on_sample=samples.append, on_event=events.append,
                       tlog_path=tmp_path / "flight.tlog", **options).start()
    vehicle = StandInVehicle(vehicle_url).start()
    wait_until(lambda: link.link_ok and len(samples) > 5, 5, "the link up and 5 samples")
    return link, vehicle, samples, events


@pytest.fixture
def linked(udp_pair, tmp_path):
    link, vehicle, samples, events = _linked(udp_pair, tmp_path)
    yield link, vehicle, samples, events
    vehicle.stop()
    link.close()


@pytest.fixture
def linked_on_a_fake_clock(udp_pair, tmp_path):
    """As `linked`, the link's time moved by the test: (link, vehicle, clock)."""
    clock = FakeClock()
    link, vehicle, _, _ = _linked(udp_pair, tmp_path, clock)
    clock.settle()
    yield link, vehicle, clock
    vehicle.stop()
    link.close()


def test_telemetry_arrives_as_samples(linked):
    link, vehicle, samples, events = linked
    assert events[0] == {"type": "link_up", "vehicle_system": 1}
    count = len(samples)
    wait_until(lambda: len(samples) >= count + 50, 5, "50 more samples")
    assert len(samples) <= vehicle.ticks_sent  # ATTITUDE closes one sample each: never two a tick
    sent = vehicle.ticks_sent
    wait_until(lambda: len(samples) >= sent, 5, f"a sample for each of the vehicle's {sent} ticks")  # none lost
    last = samples[-1]
    assert last["mode"] == "idle" and last["height_m"] == pytest.approx(4.0)
    assert last["battery_motor_v"] == pytest.approx(11.1, abs=1e-3)
    counters = link.status()["counters"]
    assert counters["bad_crc"] == counters["unknown"] == counters["drops"] == 0
    assert counters["messages"] == (counters["decoded"] + counters["ignored"] + counters["other_system"]
                                    + counters["before_vehicle"])


def test_gains_travel_as_parameters(linked):
    link, vehicle, _, _ = linked
    params = link.fetch_params()
    assert params["LLC_HGT_P"] == pytest.approx(0.7)
    assert len(params) == len(PARAMS)  # the LLC gains, the filters and the guidance settings
    assert link.set_param("LLC_HGT_P", 0.5) == pytest.approx(0.5)
    assert vehicle.gains.gain("height", "P") == pytest.approx(0.5)
    with pytest.raises(LinkError, match="keeps 0.5"):
        link.set_param("LLC_HGT_P", 99.0)  # out of the controller's range: echoed unchanged
    assert vehicle.gains.gain("height", "P") == pytest.approx(0.5)
    with pytest.raises(LinkError, match="no PARAM_VALUE"):
        link.set_param("NO_SUCH_PARAM", 1.0, timeout_s=0.2, retries=1)


def test_modes_are_commanded_and_reported(linked):
    link, vehicle, samples, events = linked
    link.set_mode("closed_loop")
    assert vehicle.mode == "closed_loop"
    wait_until(lambda: samples[-1]["mode"] == "closed_loop", 2.5, "a sample in closed_loop")
    assert {"type": "mode", "old": "idle", "new": "closed_loop"} in events
    with pytest.raises(ValueError, match="unknown mode"):
        link.set_mode("warp")


def test_mission_upload_download_and_refusal(linked):
    link, vehicle, _, _ = linked
    items = waypoint_items(WAYPOINTS, ORIGIN)
    link.upload_mission(items)
    assert vehicle.missions[-1] == items
    for item, waypoint in zip(vehicle.missions[-1], WAYPOINTS):
        assert item_waypoint(item, ORIGIN) == pytest.approx(waypoint, abs=0.01)
    assert link.download_mission() == items
    takeoff = MissionItem(1, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 5.0)
    with pytest.raises(MissionError, match="MAV_MISSION_UNSUPPORTED"):
        link.upload_mission([items[0], takeoff])
    assert len(vehicle.missions) == 1 and link.download_mission() == items  # the old mission stays


def test_mission_upload_times_out_with_retries(udp_pair):
    vehicle_url, gcs_url = udp_pair
    with MavlinkLink(gcs_url) as link:
        vehicle = StandInVehicle(vehicle_url, silent_missions=True).start()
        try:
            wait_until(lambda: link.link_ok, 5, "the link up")
            start = time.monotonic()
            with pytest.raises(MissionError, match="timed out after 3 tries"):
                link.upload_mission(waypoint_items(WAYPOINTS, ORIGIN), timeout_s=0.2, retries=2)
            assert 0.55 <= time.monotonic() - start < 2.0
            assert vehicle.missions == []
        finally:
            vehicle.stop()


def test_joystick_streams_manual_control_at_a_fixed_rate(linked_on_a_fake_clock):
    link, vehicle, clock = linked_on_a_fake_clock
    period = link.manual_period_s
    assert period == pytest.approx(1 / 20)
    assert link.manual_sent == 0  # nothing before the operator's first setpoint
    for tick in range(20):  # 1 s of the link's clock, the operator's setpoints every 0.1 s
        if tick % 2 == 0:
            link.set_joystick({"yaw_deg": 45.0, "u_mps": 0.8, "height_m": 6.0})
            last_setpoint_at = clock.now
        clock.step(period)
        assert link.manual_sent == tick + 1  # one MANUAL_CONTROL a period: 20 Hz
    wait_until(lambda: len(vehicle.setpoints) == 20, 5, "the 20 MANUAL_CONTROL at the vehicle")
    assert vehicle.setpoints[-1][1] == pytest.approx({"yaw_deg": 45.0, "u_mps": 0.8, "height_m": 6.0}, abs=0.2)

    clock.step(period / 2)  # the operator stopped: off the grid, so no step lands on the hold's end
    for _ in range(round(2 * MANUAL_HOLD_S / period)):
        sent = link.manual_sent
        clock.step(period)
        streaming = clock.now - last_setpoint_at <= MANUAL_HOLD_S
        assert link.manual_sent == sent + streaming, clock.now - last_setpoint_at  # MANUAL_HOLD_S more, no longer
    assert link.manual_sent == 27  # 7 more, the last 0.475 s after the operator's last setpoint
    wait_until(lambda: len(vehicle.setpoints) == link.manual_sent, 5, "every MANUAL_CONTROL at the vehicle")


def test_guidance_setpoints_arrive_and_a_yaw_without_rate_selects_the_yaw_loop(linked):
    link, vehicle, _, _ = linked
    link.send_guidance_setpoints({"height_m": 4.0, "u_mps": 1.0, "yaw_rate_dps": 20.0})
    wait_until(lambda: any("yaw_rate_dps" in s for _, s in vehicle.setpoints), 5, "the yaw-rate setpoint")
    rate = next(s for _, s in vehicle.setpoints if "yaw_rate_dps" in s)
    assert rate == pytest.approx({"height_m": 4.0, "u_mps": 1.0, "yaw_rate_dps": 20.0})
    vehicle.setpoints.clear()
    link.send_guidance_setpoints({"height_m": 4.0, "yaw_deg": 30.0, "pitch_deg": 5.0})
    wait_until(lambda: len(vehicle.setpoints) >= 2, 5, "the position and attitude setpoints")
    position = next(s for _, s in vehicle.setpoints if "height_m" in s)
    assert position["yaw_deg"] == pytest.approx(30.0) and position["yaw_rate_dps"] is None
    attitude = next(s for _, s in vehicle.setpoints if "pitch_deg" in s)
    assert attitude == pytest.approx({"roll_deg": 0.0, "pitch_deg": 5.0}, abs=1e-4)  # float32 q


def test_link_loss_and_recovery(udp_pair):
    vehicle_url, gcs_url = udp_pair
    events = []
    clock = FakeClock()
    with MavlinkLink(gcs_url, on_event=events.append, clock=clock) as link:
        vehicle = StandInVehicle(vehicle_url).start()
        wait_until(lambda: link.link_ok, 5, "the link up")
        vehicle.stop()
        wait_until(lambda: link.status()["counters"]["heartbeats"] == vehicle.heartbeats_sent, 5,
                   f"the vehicle's {vehicle.heartbeats_sent} HEARTBEATs read")  # the last one now, on the clock
        clock.step(LINK_TIMEOUT_S - 0.1)
        assert link.link_ok and link.status()["heartbeat_age_s"] == pytest.approx(LINK_TIMEOUT_S - 0.1)
        assert not any(e["type"] == "link_lost" for e in events)
        clock.step(0.2)  # past the link timeout: lost, at once
        assert not link.link_ok
        lost = [e for e in events if e["type"] == "link_lost"]
        assert len(lost) == 1 and lost[0]["silent_s"] == pytest.approx(LINK_TIMEOUT_S + 0.1)
        vehicle = StandInVehicle(vehicle_url).start()
        try:
            # link_ok turns true just before the reader thread emits the event: wait for both
            wait_until(lambda: link.link_ok and any(e["type"] == "link_restored" for e in events), 5,
                       "the link restored by the vehicle's HEARTBEAT")
            assert link.status()["link_losses"] == 1
        finally:
            vehicle.stop()


def test_signing_rejects_unsigned_and_wrongly_signed_commands(udp_pair):
    vehicle_url, gcs_url = udp_pair
    key = signing_key("airship secret")
    vehicle = StandInVehicle(vehicle_url, secret_key=key).start()
    try:
        samples = []
        with MavlinkLink(gcs_url, secret_key=key, on_sample=samples.append) as link:
            wait_until(lambda: len(samples) > 5, 5, "5 signed samples")
            link.set_mode("closed_loop")
            assert vehicle.mode == "closed_loop"
            counters = link.status()["counters"]
            assert counters["signed_accepted"] > 5 and counters["bad_signature"] == 0
        for secret, counter in ((None, "signing_rejected"), (signing_key("wrong"), "bad_signature")):
            before = vehicle.endpoint.status()[counter]
            with MavlinkLink(gcs_url, secret_key=secret, vehicle_system=1) as link:
                with pytest.raises(LinkError, match="no COMMAND_ACK"):
                    link.command_long(mavlink.MAV_CMD_DO_SET_MODE,
                                      mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, timeout_s=0.3, retries=1)
                if secret is not None:  # a wrong key also rejects the vehicle's own frames
                    counters = link.status()["counters"]
                    assert counters["bad_signature"] > 0 and counters["signed_accepted"] == 0
            assert vehicle.mode == "closed_loop"
            assert vehicle.endpoint.status()[counter] > before
    finally:
        vehicle.stop()


def test_tlog_reads_back_with_mavlogdump(linked, tmp_path):
    link, vehicle, samples, _ = linked
    link.set_mode("manual")
    wait_until(lambda: len(samples) > 20, 5, "20 samples (an ATTITUDE each)")
    mavlogdump = Path(sys.executable).parent / "mavlogdump.py"

    def dumped() -> list[str] | None:
        link.tlog.flush()
        out = subprocess.run([sys.executable, str(mavlogdump), "--types", "HEARTBEAT,COMMAND_LONG,ATTITUDE",
                              str(tmp_path / "flight.tlog")], capture_output=True, text=True, timeout=60,
                             env={"MAVLINK20": "1", "PATH": ""})
        assert out.returncode == 0, out.stderr
        lines = out.stdout.splitlines()  # our own HEARTBEAT goes out with the link timer's first round
        return lines if any("HEARTBEAT" in line and "type : 6" in line for line in lines) else None
    lines = wait_until(dumped, 30, "our GCS HEARTBEAT in the .tlog", interval_s=0.2)
    assert sum("ATTITUDE" in line for line in lines) > 20
    assert any("COMMAND_LONG" in line and "command : 176" in line for line in lines)
    assert any("HEARTBEAT" in line and "type : 7" in line for line in lines)  # the airship
    assert any("HEARTBEAT" in line and "type : 6" in line for line in lines)  # our GCS heartbeat
