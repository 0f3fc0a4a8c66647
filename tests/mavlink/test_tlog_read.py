"""A third-party vehicle's .tlog through the live decoder (telemetry.mavlink.tlogread): sequence
counting against an independent count of the file's gaps, positions about the vehicle's own origin
(none before its GPS fix), another vehicle's modes by pymavlink's names, truncated and MAVLink 1
logs, and the warning texts."""

from __future__ import annotations

import struct

import pytest
from pymavlink.dialects.v10 import common as mavlink1

from telemetry.mavlink.decoder import SampleDecoder
from telemetry.mavlink.dialect import mavlink
from telemetry.mavlink.link import LinkError, MavlinkLink
from telemetry.mavlink.tlogread import TlogError, read_tlog

from .conftest import free_udp_port
from .tlogs import ARDUPILOT_IDS, HOME, sequence_gaps, write_quad_tlog


@pytest.fixture(scope="module")
def quad(tmp_path_factory):
    path = tmp_path_factory.mktemp("tlog") / "quad.tlog"
    written = write_quad_tlog(path, seconds=240.0, silent=(100.0, 106.0), bad_crc_every=797)
    return path, written, read_tlog(path)


def test_drops_are_the_files_sequence_gaps_unknown_ids_included(quad):
    path, written, log = quad
    c = log.counters
    assert c.unknown > 1000  # ArduPilot's ids outside the common dialect, every one's seq counted
    assert c.bad_crc > 0
    # a bad-CRC frame (of an id in the dialect: pymavlink checks no other's) is one lost: a gap
    assert sequence_gaps(path) == written["dropped"] > 0
    assert c.drops == sequence_gaps(path) + c.bad_crc
    assert c.messages == c.decoded + c.ignored + c.other_system + c.before_vehicle


def test_no_position_before_the_fix_and_positions_about_the_vehicles_first_fix(quad):
    _, _, log = quad
    assert log.origin_source == "first_fix"
    assert log.origin[0] == pytest.approx(HOME[0], abs=1e-4) and log.origin[1] == pytest.approx(HOME[1], abs=1e-4)
    before = [s for s in log.samples if s["t_s"] < 19.9]
    after = [s for s in log.samples if s["t_s"] > 21.0]
    assert before and all(s["north_m"] is None for s in before)  # GLOBAL_POSITION_INT at 0,0: no fix
    assert all(s.get("no_origin") for s in before[5:])  # the station's warning
    assert after and all(-1.0 < s["north_m"] < 31.0 and -1.0 < s["east_m"] < 21.0 for s in after)
    assert all(s["height_m"] == pytest.approx(10.0) for s in after)
    assert [e["source"] for e in log.events if e["type"] == "origin"] == ["first_fix"]


def test_another_vehicles_modes_are_pymavlinks_names(quad):
    _, _, log = quad
    modes = [e["new"] for e in log.events if e["type"] == "mode"]
    assert modes[:3] == ["other:STABILIZE", "other:LOITER", "other:AUTO"]
    assert {s["mode"] for s in log.samples} == {"other:STABILIZE", "other:LOITER", "other:AUTO"}


def test_link_gaps_and_statustext_are_events_on_the_tlogs_clock(quad):
    _, _, log = quad
    kinds = [(e["type"], round(e["t_s"])) for e in log.events if e["type"].startswith("link")]
    assert kinds == [("link_up", 0), ("link_lost", 102), ("link_restored", 106)]
    texts = [e for e in log.events if e["type"] == "statustext"]
    assert texts and texts[0]["text"] == "EKF3 IMU0 is using GPS" and texts[0]["t_s"] == pytest.approx(15.008, abs=1e-3)
    t = [s["t_s"] for s in log.samples]
    assert t == sorted(t) and t[-1] == pytest.approx(239.753, abs=1e-3)


def test_home_position_is_the_origin_when_none_is_configured():
    out = bytearray()

    class Sink:
        def write(self, frame: bytes) -> None:
            out.extend(frame)

    vehicle = mavlink.MAVLink(Sink(), srcSystem=1, srcComponent=1)
    vehicle.send(mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_AIRSHIP, mavlink.MAV_AUTOPILOT_GENERIC, 0, 2, 4, 3))
    vehicle.send(mavlink.MAVLink_global_position_int_message(0, 0, 0, 0, 0, 0, 0, 0, 0))
    vehicle.send(mavlink.MAVLink_home_position_message(int(HOME[0] * 1e7), int(HOME[1] * 1e7), 584_000,
                                                       0, 0, 0, [1, 0, 0, 0], 0, 0, 0))
    vehicle.send(mavlink.MAVLink_global_position_int_message(
        0, int((HOME[0] + 1e-4) * 1e7), int(HOME[1] * 1e7), 594_000, 10_000, 0, 0, 0, 0))
    parser = mavlink.MAVLink(None)
    decoder = SampleDecoder()
    needs = []
    for msg in parser.parse_buffer(bytes(out)):
        decoder.feed(msg)
        needs.append(decoder.needs_origin)
    assert needs == [False, True, False, False]
    assert decoder.origin_source == "home" and decoder.sample["mode"] == "closed_loop"
    assert decoder.sample["north_m"] == pytest.approx(11.09, abs=0.05)
    assert abs(decoder.sample["east_m"]) < 0.01 and decoder.sample["height_m"] == pytest.approx(10.0)


def test_a_truncated_log_reads_to_its_last_whole_frame(quad, tmp_path):
    path, _, whole = quad
    cut = tmp_path / "cut.tlog"
    cut.write_bytes(path.read_bytes()[:-5])
    log = read_tlog(cut)
    assert whole.frames - 2 <= log.frames < whole.frames
    assert len(log.samples) >= len(whole.samples) - 1


def test_a_mavlink1_log(tmp_path):
    frames = bytearray()

    class Sink:
        def write(self, frame: bytes) -> None:
            frames.extend(struct.pack(">Q", int(1.7e15) + len(frames) * 1000) + frame)

    vehicle = mavlink1.MAVLink(Sink(), srcSystem=3, srcComponent=1)
    for step in range(50):
        if step % 10 == 0:
            vehicle.send(mavlink1.MAVLink_heartbeat_message(mavlink.MAV_TYPE_AIRSHIP, mavlink.MAV_AUTOPILOT_GENERIC,
                                                            0, 4, 4, 3))
        vehicle.send(mavlink1.MAVLink_attitude_message(step * 20, 0.1, 0, 0, 0, 0, 0))
        if step == 20:
            vehicle.seq += 3  # three lost
    path = tmp_path / "v1.tlog"
    path.write_bytes(bytes(frames))
    log = read_tlog(path)
    assert bytes(frames)[8] == 0xFE and log.vehicle_type == mavlink.MAV_TYPE_AIRSHIP
    assert len(log.samples) == 50 and log.samples[-1]["mode"] == "waypoint"
    assert log.counters.drops == 3 == sequence_gaps(path, system=3)


def test_not_a_mavlink_log(tmp_path):
    junk = tmp_path / "junk.tlog"
    junk.write_bytes(b"this is not a tlog\n" * 500)
    with pytest.raises(TlogError, match="not a MAVLink log"):
        read_tlog(junk)
    empty = tmp_path / "empty.tlog"
    empty.write_bytes(b"")
    with pytest.raises(TlogError, match="empty"):
        read_tlog(empty)


def test_the_parameter_warning_says_what_it_counts():
    link = MavlinkLink(f"udpout:127.0.0.1:{free_udp_port()}").start()
    try:
        link.decoder.vehicle_system = 1
        with pytest.raises(LinkError) as refused:
            link.fetch_params(timeout_s=0.05, retries=1)
    finally:
        link.close()
    assert str(refused.value) == "parameter list not received: no PARAM_VALUE after 2 PARAM_REQUEST_LIST tries"
    assert "None" not in str(refused.value)


def test_the_generators_ids_are_outside_the_dialect():
    assert not set(ARDUPILOT_IDS) & set(mavlink.mavlink_map)
