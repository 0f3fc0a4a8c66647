"""The ground station's MavlinkLink against a real VehicleEndpoint over UDP on 127.0.0.1."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

from telemetry.mavlink.link import LinkError, MavlinkLink, signing_key
from telemetry.mavlink.mission import MissionError, MissionItem, item_waypoint, waypoint_items
from telemetry.mavlink.params import PARAMS
from telemetry.mavlink.dialect import mavlink

from .conftest import ORIGIN, StandInVehicle, wait_until

WAYPOINTS = [[0.0, 0.0, -3.0], [20.0, 0.0, -3.0], [20.0, 15.0, -5.0]]


@pytest.fixture
def linked(udp_pair, tmp_path):
    vehicle_url, gcs_url = udp_pair
    samples, events = [], []
    link = MavlinkLink(gcs_url, on_sample=samples.append, on_event=events.append,
                       tlog_path=tmp_path / "flight.tlog").start()
    vehicle = StandInVehicle(vehicle_url).start()
    assert wait_until(lambda: link.link_ok and len(samples) > 5)
    yield link, vehicle, samples, events
    vehicle.stop()
    link.close()


def test_telemetry_arrives_as_samples(linked):
    link, vehicle, samples, events = linked
    assert events[0] == {"type": "link_up", "vehicle_system": 1}
    count = len(samples)
    time.sleep(1.0)
    assert 40 <= len(samples) - count <= 60  # ATTITUDE at 50 Hz closes one sample each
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
    assert wait_until(lambda: samples[-1]["mode"] == "closed_loop", 2.5)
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
            assert wait_until(lambda: link.link_ok)
            start = time.monotonic()
            with pytest.raises(MissionError, match="timed out after 3 tries"):
                link.upload_mission(waypoint_items(WAYPOINTS, ORIGIN), timeout_s=0.2, retries=2)
            assert 0.55 <= time.monotonic() - start < 2.0
            assert vehicle.missions == []
        finally:
            vehicle.stop()


def test_joystick_streams_manual_control_at_a_fixed_rate(linked):
    link, vehicle, _, _ = linked
    start = time.monotonic()
    while time.monotonic() - start < 1.0:
        link.set_joystick({"yaw_deg": 45.0, "u_mps": 0.8, "height_m": 6.0})
        time.sleep(0.1)
    time.sleep(0.1)
    arrivals = [t for t, _ in vehicle.setpoints]
    assert len(arrivals) >= 15  # 20 Hz for 1 s
    gaps = sorted(b - a for a, b in zip(arrivals, arrivals[1:]))
    assert gaps[len(gaps) // 2] == pytest.approx(0.05, abs=0.021)  # 20 Hz, seen through a 50 Hz loop
    assert gaps[int(0.9 * len(gaps))] < 0.1  # at least 10 Hz (a loaded machine may delay one or two)
    assert vehicle.setpoints[-1][1] == pytest.approx({"yaw_deg": 45.0, "u_mps": 0.8, "height_m": 6.0}, abs=0.2)
    time.sleep(0.8)
    count = len(vehicle.setpoints)
    time.sleep(0.3)
    assert len(vehicle.setpoints) == count  # the operator stopped: so does MANUAL_CONTROL


def test_guidance_setpoints_arrive_and_a_yaw_without_rate_selects_the_yaw_loop(linked):
    link, vehicle, _, _ = linked
    link.send_guidance_setpoints({"height_m": 4.0, "u_mps": 1.0, "yaw_rate_dps": 20.0})
    assert wait_until(lambda: any("yaw_rate_dps" in s for _, s in vehicle.setpoints))
    rate = next(s for _, s in vehicle.setpoints if "yaw_rate_dps" in s)
    assert rate == pytest.approx({"height_m": 4.0, "u_mps": 1.0, "yaw_rate_dps": 20.0})
    vehicle.setpoints.clear()
    link.send_guidance_setpoints({"height_m": 4.0, "yaw_deg": 30.0, "pitch_deg": 5.0})
    assert wait_until(lambda: len(vehicle.setpoints) >= 2)
    position = next(s for _, s in vehicle.setpoints if "height_m" in s)
    assert position["yaw_deg"] == pytest.approx(30.0) and position["yaw_rate_dps"] is None
    attitude = next(s for _, s in vehicle.setpoints if "pitch_deg" in s)
    assert attitude == pytest.approx({"roll_deg": 0.0, "pitch_deg": 5.0}, abs=1e-4)  # float32 q


def test_link_loss_and_recovery(udp_pair):
    vehicle_url, gcs_url = udp_pair
    events = []
    with MavlinkLink(gcs_url, on_event=events.append) as link:
        vehicle = StandInVehicle(vehicle_url).start()
        assert wait_until(lambda: link.link_ok)
        vehicle.stop()
        lost_at = time.monotonic()
        assert wait_until(lambda: not link.link_ok, 4.5)
        assert 2.9 <= time.monotonic() - lost_at <= 4.5
        assert wait_until(lambda: any(e["type"] == "link_lost" for e in events), 1.0)
        vehicle = StandInVehicle(vehicle_url).start()
        try:
            # link_ok turns true just before the reader thread emits the event: wait for both
            assert wait_until(lambda: link.link_ok and any(e["type"] == "link_restored" for e in events), 3.0)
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
            assert wait_until(lambda: len(samples) > 5)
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
    link, vehicle, _, _ = linked
    link.set_mode("manual")
    time.sleep(0.5)
    link.tlog.flush()
    mavlogdump = Path(sys.executable).parent / "mavlogdump.py"
    out = subprocess.run([sys.executable, str(mavlogdump), "--types", "HEARTBEAT,COMMAND_LONG,ATTITUDE",
                          str(tmp_path / "flight.tlog")], capture_output=True, text=True, timeout=60,
                         env={"MAVLINK20": "1", "PATH": ""})
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert sum("ATTITUDE" in line for line in lines) > 20
    assert any("COMMAND_LONG" in line and "command : 176" in line for line in lines)
    assert any("HEARTBEAT" in line and "type : 7" in line for line in lines)  # the airship
    assert any("HEARTBEAT" in line and "type : 6" in line for line in lines)  # our GCS heartbeat
