"""A geofence uploaded to `airship-gs sitl` by the mission protocol's fence type over real UDP on
127.0.0.1 (the ground station's MavlinkLink): kept, downloaded back, refused when it is no fence,
and enforced by the SITL's guidance (a breach STATUSTEXT naming the fence; the airship holds inside;
SYS_STATUS's geofence health bit clear while it holds). The ground station's MAVLink source shows
the breach as the lasting GUI warning until the mode changes."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from control.guidance_runner import breached_fence
from telemetry.geofence import FENCE_MISSION_TYPE, fence_from_items, fence_items, parse_geofence
from telemetry.mavlink.dialect import DIALECT, mavlink, mavutil
from telemetry.mavlink.link import MavlinkLink
from telemetry.mavlink.mission import MissionError, MissionItem, waypoint_items
from telemetry.missions import GeodeticOrigin, Mission, timeline_items
from tests.waiting import wait_until

from .conftest import free_udp_port

REPO = Path(__file__).resolve().parents[2]
ORIGIN = (45.5, -73.6, 30.0)
EDGE_E_M = 12.0
FENCE = parse_geofence({"polygons": [{"inclusion": True, "vertices": [[-20, -20], [20, -20], [20, EDGE_E_M],
                                                                      [-20, EDGE_E_M]]}],
                        "circles": [{"inclusion": False, "center": [-10, -10], "radius_m": 3}]})


@pytest.fixture
def sitl_link():
    port = free_udp_port()
    samples, events = [], []
    link = MavlinkLink(f"udpin:127.0.0.1:{port}", on_sample=samples.append, on_event=events.append).start()
    sitl = subprocess.Popen([sys.executable, "-m", "cli.main", "sitl", "--mavlink", f"udpout:127.0.0.1:{port}",
                             "--origin", ",".join(map(str, ORIGIN)), "--duration", "300"],
                            cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        wait_until(lambda: link.link_ok and len(samples) > 5, 60, "the SITL's link up and 5 samples")
        yield link, samples, events
    finally:
        link.close()
        sitl.terminate()
        sitl.communicate(timeout=20)


def test_the_fence_is_kept_downloaded_refused_when_bad_and_enforced_by_the_sitls_guidance(sitl_link):
    link, samples, events = sitl_link
    link.upload_mission(fence_items(FENCE, ORIGIN), mission_type=FENCE_MISSION_TYPE)
    back = fence_from_items(link.download_mission(mission_type=FENCE_MISSION_TYPE), ORIGIN)
    assert [p.inclusion for p in back.polygons] == [True] and back.circles[0].radius_m == 3.0
    for got, sent in zip(back.polygons[0].vertices, FENCE.polygons[0].vertices):
        assert got == pytest.approx(sent, abs=0.02)
    incomplete = fence_items(FENCE, ORIGIN)[:2]  # two vertices of a polygon of four
    with pytest.raises(MissionError, match="refused the fence"):
        link.upload_mission(incomplete, mission_type=FENCE_MISSION_TYPE)
    rally = [MissionItem(0, 0, 5100, 455000000, -736000000, 0.0)]  # MAV_CMD_NAV_RALLY_POINT
    with pytest.raises(MissionError, match="MAV_MISSION_UNSUPPORTED"):
        link.upload_mission(rally, mission_type=FENCE_MISSION_TYPE)
    assert len(link.download_mission(mission_type=FENCE_MISSION_TYPE)) == 5  # the old fence stays
    assert len(link.download_mission()) == 0  # the mission is a list of its own

    link.upload_mission(waypoint_items([[0.0, 0.0, -3.0], [0.0, 40.0, -3.0]], ORIGIN))
    link.set_mode("waypoint")
    breach = wait_until(lambda: [e for e in events if e.get("type") == "statustext"
                                 and breached_fence(e["text"])], 90, "the SITL's breach STATUSTEXT")
    assert breached_fence(breach[0]["text"]) == "inclusion polygon 0"
    assert breach[0]["severity"] == mavlink.MAV_SEVERITY_WARNING
    count = len(samples)
    wait_until(lambda: len(samples) > count + 250, 30, "5 s more of samples")
    east = [s["east_m"] for s in samples if s.get("east_m") is not None]
    assert 5.0 < east[-1] and max(east) < EDGE_E_M  # held inside, near where it was stopped


def test_a_timeline_uploads_as_holds_speeds_and_a_jump_the_sitl_keeps(sitl_link):
    """A mission with a timeline goes to a vehicle as the items a WPL export writes (what the
    ground station's MAVLink source uploads): the SITL accepts them and returns them as sent."""
    link, _, _ = sitl_link
    mission = Mission(name="timeline", waypoints=[[0, 0, -3], [0, 10, -3], [10, 10, -3]],
                      leg_speeds_mps=[None, 0.5, None], holds_s=[0, 4, 0], loop_to=0)
    items = timeline_items(mission, GeodeticOrigin(lat_deg=ORIGIN[0], lon_deg=ORIGIN[1], alt_m=ORIGIN[2]))
    link.upload_mission(items)
    back = link.download_mission()
    assert [(i.command, i.param1, i.param2) for i in back] == [(i.command, i.param1, i.param2) for i in items]
    assert [i.command for i in back] == [16, 16, 178, 16, 178, 177]  # a hold in param1, speeds, the loop
    assert (back[1].param1, back[2].param2, back[-1].param1, back[-1].param2) == (4.0, 0.5, 0.0, -1.0)


def test_the_ground_station_uploads_a_stored_missions_fence_and_the_sitl_holds_inside_it(tmp_path):
    """The server's MAVLink source: POST /api/session/mission uploads the fence (mission_type FENCE)
    before the waypoints, the SITL's breach reaches the flight's events and is the session's
    warning until the mode changes, and the flight's .tlog has SYS_STATUS's geofence health bit
    clear while the SITL holds."""
    from .conftest import LiveServer

    port = free_udp_port()
    sitl = subprocess.Popen([sys.executable, "-m", "cli.main", "sitl", "--mavlink", f"udpout:127.0.0.1:{port}",
                             "--duration", "300"], cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        with LiveServer(tmp_path) as server, server.client() as api:
            mission = api.post("/api/missions", json={"name": "fenced", "waypoints": [[0, 0, -3], [0, 40, -3]],
                                                      "geofence": FENCE.model_dump()})
            assert mission.status_code == 201, mission.text
            session = api.post("/api/session", json={"source": "mavlink", "url": f"udpin:127.0.0.1:{port}"})
            assert session.status_code == 201, session.text
            flight = session.json()["flight_id"]
            wait_until(lambda: api.get("/api/session").json()["link"]["link_ok"], 90, "the SITL's link up")
            r = api.post("/api/session/mission", json={"mission_id": mission.json()["id"]})
            assert r.status_code == 200, r.text

            def breach():
                events = api.get(f"/api/flights/{flight}").json()["events"]
                return [e for e in events if breached_fence(str(e["data"].get("text", "")))]
            event = wait_until(breach, 90, "the SITL's breach STATUSTEXT among the flight's events")[0]
            assert breached_fence(event["data"]["text"]) == "inclusion polygon 0"
            warned = wait_until(lambda: [w for w in api.get("/api/session").json()["warnings"]
                                         if w.startswith("geofence breach (inclusion polygon 0)")],
                                20, "the session's breach warning")
            assert "holds inside the fence until the mode changes" in warned[0]
            t_breach = api.get("/api/session").json()["t_s"]
            wait_until(lambda: api.get("/api/session").json()["t_s"] > t_breach + 3.0, 30, "3 s more of flight")
            assert any(w.startswith("geofence breach") for w in api.get("/api/session").json()["warnings"])
            assert api.put("/api/session/mode", json={"mode": "closed_loop"}).status_code == 200
            wait_until(lambda: not [w for w in api.get("/api/session").json()["warnings"]
                                    if w.startswith("geofence breach")], 20, "the breach warning cleared")
            t_cleared = api.get("/api/session").json()["t_s"]
            wait_until(lambda: api.get("/api/session").json()["t_s"] > t_cleared + 2.5, 30, "2.5 s more of flight")
            assert api.delete("/api/session").status_code == 200
            east = api.get(f"/api/flights/{flight}/log.csv", params={"columns": "east_m"}).text.split()[1:]
            assert max(float(e) for e in east if e) < EDGE_E_M  # held inside
            tlog = tmp_path / "link.tlog"
            tlog.write_bytes(api.get(f"/api/flights/{flight}/link.tlog").content)
    finally:
        sitl.terminate()
        out, _ = sitl.communicate(timeout=20)
    assert "'missions_completed': 1" in out  # the waypoints; the fence went to its own list
    assert _geofence_health(tlog) == [True, False, True]  # healthy, breached while it held, healthy


def _geofence_health(tlog: Path) -> list[bool]:
    """SYS_STATUS's geofence health in a .tlog, once per change, from its first with a fence (present
    and enabled) on."""
    bit, health = mavlink.MAV_SYS_STATUS_GEOFENCE, []
    log = mavutil.mavlink_connection(str(tlog), dialect=DIALECT)
    while (msg := log.recv_match(type="SYS_STATUS")) is not None:
        if msg.onboard_control_sensors_present & msg.onboard_control_sensors_enabled & bit:
            healthy = bool(msg.onboard_control_sensors_health & bit)
            if not health or health[-1] != healthy:
                health.append(healthy)
    log.close()
    return health
