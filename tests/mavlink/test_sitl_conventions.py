"""`airship-gs sitl` speaking the conventions real ground stations use, over real UDP on 127.0.0.1
with pymavlink frames: a southern/western origin on the command line (a negative number after
`--origin`, with or without `=`) is the one the SITL reports; a refused PARAM_SET is answered by a
STATUSTEXT naming the limit besides the PARAM_VALUE of the value in force; HOME_POSITION (at 1 Hz
and on request), MISSION_CURRENT and MISSION_ITEM_REACHED, shown in the ground station's link status; a seq-0 home row in
MAV_FRAME_GLOBAL (ArduPilot's convention) accepted on upload, returned on download, not flown; an upload converted as a
file's items are (TAKEOFF, DO_JUMP...), or refused as a whole with a STATUSTEXT naming the item."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from telemetry.mavlink.dialect import DIALECT, mavlink
from tests.waiting import wait_until

from .conftest import free_udp_port, running_sitl

REPO = Path(__file__).resolve().parents[2]


def _connection(url: str):
    os.environ["MAVLINK20"] = "1"
    from pymavlink import mavutil

    return mavutil.mavlink_connection(url, source_system=255, dialect=DIALECT)


@pytest.mark.parametrize("origin_args", [["--origin=-35.36,149.16,584"], ["--origin", "-35.36,149.16,584"]],
                         ids=["equals", "space"])
def test_sitl_with_a_negative_origin_reports_it(origin_args):
    port = free_udp_port()
    gcs = _connection(f"udpin:127.0.0.1:{port}")
    sitl = subprocess.Popen([sys.executable, "-m", "cli.main", "sitl", "--mavlink", f"udpout:127.0.0.1:{port}",
                             *origin_args, "--duration", "60"],
                            cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        position = gcs.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=60)
    finally:
        sitl.terminate()
        _, err = sitl.communicate(timeout=20)
        gcs.close()
    assert position is not None, err
    assert position.lat / 1e7 == pytest.approx(-35.36, abs=1e-4)
    assert position.lon / 1e7 == pytest.approx(149.16, abs=1e-4)


@pytest.fixture
def sitl_and_gcs():
    """The real SitlVehicle on its own thread in real time, and a pymavlink ground station listening."""
    with running_sitl((-35.36, 149.16, 584.0), heartbeat_timeout_s=30) as pair:
        yield pair


def test_a_refused_param_set_says_why_and_echoes_the_value_in_force(sitl_and_gcs):
    vehicle, gcs = sitl_and_gcs
    before = vehicle._params()["LLC_ROLL_P"]
    gcs.mav.param_set_send(1, 1, b"LLC_ROLL_P", 999.0, mavlink.MAV_PARAM_TYPE_REAL32)
    text = gcs.recv_match(type="STATUSTEXT", blocking=True, timeout=20,
                          condition="'LLC_ROLL_P' in STATUSTEXT.text")
    assert text is not None and text.severity == mavlink.MAV_SEVERITY_WARNING
    assert text.text.startswith("LLC_ROLL_P: 999 is out of range [0, ")
    value = gcs.recv_match(type="PARAM_VALUE", blocking=True, timeout=20)  # sent after the STATUSTEXT
    assert value.param_id == "LLC_ROLL_P" and value.param_value == pytest.approx(before)
    gcs.mav.param_set_send(1, 1, b"HLC_SWITCH_R", -5.0, mavlink.MAV_PARAM_TYPE_REAL32)
    text = gcs.recv_match(type="STATUSTEXT", blocking=True, timeout=20,
                          condition="'HLC_SWITCH_R' in STATUSTEXT.text")
    assert text is not None and text.text == "HLC_SWITCH_R: -5 must be greater than 0"
    value = gcs.recv_match(type="PARAM_VALUE", blocking=True, timeout=20)
    assert value.param_id == "HLC_SWITCH_R" and value.param_value == 4.0
    gcs.mav.param_set_send(1, 1, b"LLC_ROLL_P", 0.5, mavlink.MAV_PARAM_TYPE_REAL32)  # accepted: no STATUSTEXT
    value = gcs.recv_match(type="PARAM_VALUE", blocking=True, timeout=20)
    assert value.param_id == "LLC_ROLL_P" and value.param_value == pytest.approx(0.5)
    assert vehicle.endpoint.status()["param_refused"] == 2


def test_home_position_on_request_and_at_1_hz(sitl_and_gcs):
    _, gcs = sitl_and_gcs
    home = gcs.recv_match(type="HOME_POSITION", blocking=True, timeout=20)  # the 1 Hz stream
    assert (home.latitude, home.longitude, home.altitude) == (-353600000, 1491600000, 584000)
    gcs.mav.command_long_send(1, 1, mavlink.MAV_CMD_REQUEST_MESSAGE, 0, mavlink.MAVLINK_MSG_ID_HOME_POSITION,
                              0, 0, 0, 0, 0, 0)
    ack = gcs.recv_match(type="COMMAND_ACK", blocking=True, timeout=20)
    assert ack.command == mavlink.MAV_CMD_REQUEST_MESSAGE and ack.result == mavlink.MAV_RESULT_ACCEPTED
    gcs.mav.command_long_send(1, 1, mavlink.MAV_CMD_GET_HOME_POSITION, 0, 0, 0, 0, 0, 0, 0, 0)
    ack = gcs.recv_match(type="COMMAND_ACK", blocking=True, timeout=20)
    assert ack.command == mavlink.MAV_CMD_GET_HOME_POSITION and ack.result == mavlink.MAV_RESULT_ACCEPTED


def test_the_link_shows_home_the_waypoint_flown_to_and_those_reached():
    from flight.sitl import SitlVehicle
    from telemetry.mavlink.link import MavlinkLink
    from telemetry.mavlink.mission import waypoint_items

    port = free_udp_port()
    origin = (-35.36, 149.16, 584.0)
    link = MavlinkLink(f"udpin:127.0.0.1:{port}", origin=origin).start()
    vehicle = SitlVehicle(f"udpout:127.0.0.1:{port}", origin=origin)
    stop = threading.Event()
    thread = threading.Thread(target=vehicle.run, args=(stop,), daemon=True)
    thread.start()
    try:
        wait_until(lambda: link.link_ok, 30, "the link up")
        link.upload_mission(waypoint_items([[3.0, 0.0, -2.0], [30.0, 0.0, -2.0], [60.0, 0.0, -2.0]], origin))
        link.set_mode("waypoint")
        mission = wait_until(lambda: (m := link.status()["mission"])["reached"] >= 1 and m, 120,
                             "a MISSION_ITEM_REACHED in the link's status")
        assert mission["home"] == pytest.approx(list(origin), abs=1e-6)
        assert mission["reached_seq"] == 1  # the guidance flies waylines: seq 0 starts the first one
        wait_until(lambda: link.status()["mission"]["current_seq"] == 2, 10, "MISSION_CURRENT 2: flying to seq 2")
    finally:
        stop.set()
        thread.join(timeout=10)
        vehicle.close()
        link.close()


def test_a_seq_0_home_item_in_frame_0_is_accepted_kept_and_not_flown(sitl_and_gcs):
    vehicle, gcs = sitl_and_gcs
    rows = [(0, mavlink.MAV_FRAME_GLOBAL, -35.36, 149.16, 584.0),  # a WPL file's home row
            (1, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, -35.3597, 149.16, 3.0),
            (2, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, -35.3597, 149.1604, 4.0)]
    gcs.mav.mission_count_send(1, 1, len(rows), mavlink.MAV_MISSION_TYPE_MISSION)
    for _ in rows:
        request = gcs.recv_match(type=["MISSION_REQUEST_INT", "MISSION_REQUEST"], blocking=True, timeout=20)
        seq, frame, lat, lon, alt = rows[request.seq]
        gcs.mav.mission_item_int_send(1, 1, seq, frame, mavlink.MAV_CMD_NAV_WAYPOINT, int(seq == 0), 1,
                                      0, 0, 0, 0, int(round(lat * 1e7)), int(round(lon * 1e7)), alt,
                                      mavlink.MAV_MISSION_TYPE_MISSION)
    ack = gcs.recv_match(type="MISSION_ACK", blocking=True, timeout=20)
    assert ack.type == mavlink.MAV_MISSION_ACCEPTED
    wait_until(lambda: len(vehicle.waypoints) == 2, 10, "the two waypoints flown (not the home row)")
    assert vehicle.waypoints[0] == pytest.approx((33.3, 0.0, -3.0), abs=0.5)
    assert vehicle.endpoint.streamer.mission_seqs == [1, 2]  # MISSION_CURRENT counts the home row
    gcs.mav.mission_request_list_send(1, 1, mavlink.MAV_MISSION_TYPE_MISSION)  # `wp list`
    count = gcs.recv_match(type="MISSION_COUNT", blocking=True, timeout=20)
    assert count.count == 3
    back = []
    for seq in range(3):
        gcs.mav.mission_request_int_send(1, 1, seq, mavlink.MAV_MISSION_TYPE_MISSION)
        item = gcs.recv_match(type="MISSION_ITEM_INT", blocking=True, timeout=20)
        back.append((item.seq, item.frame, item.x * 1e-7, item.y * 1e-7, item.z))
    assert back == [pytest.approx(row, abs=1e-6) for row in rows]
    gcs.mav.mission_request_send(1, 1, 0, mavlink.MAV_MISSION_TYPE_MISSION)  # the legacy MISSION_ITEM
    home = gcs.recv_match(type="MISSION_ITEM", blocking=True, timeout=20)
    assert (home.seq, home.frame) == (0, mavlink.MAV_FRAME_GLOBAL)
    assert (home.x, home.y, home.z) == pytest.approx((-35.36, 149.16, 584.0), abs=1e-5)


def _upload(gcs, rows) -> tuple[object, list]:
    """Upload (seq, frame, command, param1, param2, lat, lon, alt) rows; the MISSION_ACK and the
    STATUSTEXTs that came before it."""
    gcs.mav.mission_count_send(1, 1, len(rows), mavlink.MAV_MISSION_TYPE_MISSION)
    for _ in rows:
        request = gcs.recv_match(type=["MISSION_REQUEST_INT", "MISSION_REQUEST"], blocking=True, timeout=20)
        seq, frame, command, p1, p2, lat, lon, alt = rows[request.seq]
        gcs.mav.mission_item_int_send(1, 1, seq, frame, command, int(seq == 0), 1, p1, p2, 0, 0,
                                      int(round(lat * 1e7)), int(round(lon * 1e7)), alt, mavlink.MAV_MISSION_TYPE_MISSION)
    texts = []
    while (msg := gcs.recv_match(type=["MISSION_ACK", "STATUSTEXT"], blocking=True, timeout=20)) is not None:
        if msg.get_type() == "MISSION_ACK":
            return msg, texts
        texts.append(msg)
    raise AssertionError("no MISSION_ACK")


def test_an_upload_is_converted_as_a_files_items_or_refused_naming_the_item(sitl_and_gcs):
    vehicle, gcs = sitl_and_gcs
    rel = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
    rows = [(0, mavlink.MAV_FRAME_GLOBAL, 16, 0, 0, -35.36, 149.16, 584.0),
            (1, rel, mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0.0, 0.0, 3.0),
            (2, rel, 16, 0, 0, -35.3597, 149.16, 3.0),
            (3, rel, 16, 0, 0, -35.3597, 149.1604, 3.0),
            (4, rel, mavlink.MAV_CMD_DO_JUMP, 2, 1, 0.0, 0.0, 0.0),
            (5, rel, 16, 0, 0, -35.36, 149.16, 3.0)]
    assert _upload(gcs, rows)[0].type == mavlink.MAV_MISSION_ACCEPTED
    wait_until(lambda: len(vehicle.waypoints) == 6, 10, "the climb, the jump unrolled and the last waypoint")
    assert vehicle.waypoints[0] == pytest.approx([0.0, 0.0, -3.0], abs=0.01)  # TAKEOFF: a climb where it is
    assert vehicle.endpoint.streamer.mission_seqs == [1, 2, 3, 2, 3, 5]  # MISSION_CURRENT: the item flown
    bad = rows[:2] + [(2, rel, mavlink.MAV_CMD_NAV_VTOL_TAKEOFF, 0, 0, -35.3597, 149.16, 3.0)]
    ack, chunks = _upload(gcs, bad)  # the reason first, in MAVLink 2's chunks of a longer text
    assert ack.type == mavlink.MAV_MISSION_UNSUPPORTED
    assert len(chunks) >= 2 and all(len(c.text) == 50 for c in chunks[:-1]) and len(chunks[-1].text) < 50
    assert [c.chunk_seq for c in chunks] == list(range(len(chunks))) and len({c.id for c in chunks}) == 1
    assert all(c.severity == mavlink.MAV_SEVERITY_WARNING for c in chunks)
    assert "".join(c.text for c in chunks).startswith(
        "mission refused: items: 1 item(s) the airship cannot fly: item 2: MAV_CMD_NAV_VTOL_TAKEOFF")
    assert len(vehicle.waypoints) == 6 and len(vehicle.endpoint.missions.items) == 6  # the old mission stays
