"""The ground station's guidance flying a vehicle without its own (session guidance "ground").

End to end against `airship-gs sitl --no-guidance` over UDP on 127.0.0.1: a short stored mission is
flown by setpoints (SET_POSITION_TARGET_LOCAL_NED + SET_ATTITUDE_TARGET at 20 Hz) with the vehicle
in closed_loop; another mode stops it; link loss stops the setpoints and a vehicle that comes back
in another mode is not re-armed; with guidance "vehicle" the same vehicle refuses the mission (409).
Plus GroundGuidance against a recording stand-in link, and the bad-input edges.
"""

from __future__ import annotations

import json
import math
import time

import pytest
from websockets.sync.client import connect

from cli.main import main
from server.db.models import Mission
from server.sources.ground_guidance import GroundGuidance, measurement
from tests.waiting import wait_until

from .conftest import LiveServer, TimerRounds, circle_sample, free_udp_port
from .test_server_e2e import start_sitl, stop_sitl

# short (about 15 s at 1 m/s), and each target is switched within its radius (a right-angle corner
# at [8, 0] would pass the end of the second wayline instead, as the vehicle's own guidance does too)
WAYPOINTS = [[0.0, 0.0, -2.0], [8.0, 0.0, -3.0], [12.0, 8.0, -3.0]]
SWITCH_RADIUS_M = 4.0  # GuidanceConfig's default


def collect(ws, until, timeout_s: float) -> list[dict]:
    """WebSocket messages up to and including the first for which `until` holds."""
    out, deadline = [], time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        msg = json.loads(ws.recv(timeout=max(deadline - time.monotonic(), 0.01)))
        out.append(msg)
        if until(msg):
            return out
    raise AssertionError(f"not seen in {timeout_s} s; last events: "
                         f"{[m['kind'] for m in out if m['type'] == 'event'][-10:]}")


def is_event(kind: str, **data):
    return lambda m: m["type"] == "event" and m["kind"] == kind and all(m["data"].get(k) == v for k, v in data.items())


def sent(api) -> int:
    return api.get("/api/session").json()["link"]["counters"]["guidance_setpoints_sent"]


def store_mission(server) -> int:
    with server.app.state.sessionmaker() as db, db.begin():
        mission = Mission(name="short", waypoints=WAYPOINTS, guidance={}, origin=None)
        db.add(mission)
        db.flush()
        return mission.id


@pytest.mark.slow
def test_ground_guidance_flies_a_vehicle_without_guidance(tmp_path):
    port = free_udp_port()
    url = f"udpin:127.0.0.1:{port}"
    sitl = start_sitl(port, "--no-guidance")
    try:
        with LiveServer(tmp_path) as server, server.client() as api, \
                connect(f"{server.ws_url}/ws/telemetry") as ws:
            r = api.post("/api/session", json={"source": "mavlink", "url": url, "guidance": "ground"})
            assert r.status_code == 201, r.text
            wait_until(lambda: sitl.poll() is not None or api.get("/api/session").json()["link"]["link_ok"], 30,
                       "the link up (or the SITL ended)")
            assert sitl.poll() is None, sitl.communicate()[1]
            assert "hlc" in api.get("/api/session/gains").json()["gains"]  # the guidance settings live here
            mission_id = store_mission(server)

            # the mission, kept in the ground station, flown by setpoints
            started = time.monotonic()
            r = api.post("/api/session/mission", json={"mission_id": mission_id})
            assert r.status_code == 200, r.text
            flown = collect(ws, is_event("mission_complete"), 60.0)
            flight_s = time.monotonic() - started
            sent_at_end = sent(api)
            samples = [m for m in flown if m["type"] == "sample"]
            events = [m for m in flown if m["type"] == "event"]
            assert any(e["kind"] == "mission_loaded" and e["data"]["guidance"] == "ground" for e in events)
            assert not any(e["kind"] == "mission_uploaded" for e in events)
            assert any(e["kind"] == "vehicle_mode" and e["data"]["to"] == "closed_loop" for e in events)
            reached = [e["data"] for e in events if e["kind"] == "waypoint_reached"]
            assert [e["index"] for e in reached] == [1, 2]
            assert all(e["distance_m"] <= SWITCH_RADIUS_M for e in reached)
            for index in (1, 2):  # the vehicle's reported position reached each target's switch radius
                closest = min(math.dist((s["north_m"], s["east_m"], s["down_m"]), WAYPOINTS[index])
                              for s in samples if s["north_m"] is not None)
                assert closest <= SWITCH_RADIUS_M + 1e-6, (index, closest)
            first = next(i for i, s in enumerate(samples) if s["mode"] == "waypoint")
            flying = samples[first:]  # relabelled from the vehicle's closed_loop once its HEARTBEAT says so
            assert len(flying) > 200 and all(s["mode"] == "waypoint" for s in flying)
            # the sample whose step completed the mission, and any that came before its event (a source's
            # events reach the stream at the session's next 50 Hz tick, a live vehicle's samples at once)
            done = next(i for i, s in enumerate(flying) if s["u_d_mps"] == 0.0)
            assert all(s["u_d_mps"] == 0.0 and s["wp_index"] == 2 for s in flying[done:]), flying[done:]
            odd = [s for s in flying[:done] if s["yaw_d_deg"] is None or s["height_d_m"] is None
                   or s["u_d_mps"] != 1.0 or s["wp_index"] not in (1, 2)]
            assert not odd, [(s["t_s"], s["yaw_d_deg"], s["height_d_m"], s["u_d_mps"], s["wp_index"]) for s in odd][:5]
            assert max(s["height_d_m"] for s in flying) > 2.5  # toward the waylines' 3 m
            assert max(s["yaw_d_deg"] for s in flying if s["wp_index"] == 2) > 30.0  # turning toward the east
            assert any(s["xtrack_m"] is not None for s in flying)
            rate_hz = sent_at_end / flight_s
            assert rate_hz > 15.0, rate_hz  # 20 Hz from the closed_loop ACK on (a busy 2-core CI machine slips)
            status = api.get("/api/session").json()["link"]["guidance"]
            assert status["where"] == "ground" and status["active"] and status["mission_complete"]
            r = api.put("/api/session/setpoints", json={"height_m": 2.0})
            assert r.status_code == 422 and "setpoints" in r.text  # the guidance is flying

            # another mode stops it, at once (not after the stream's hold); waypoint again starts it over
            timer = TimerRounds(server.app.state.runtime.current().source.mav)
            assert api.put("/api/session/mode", json={"mode": "closed_loop"}).status_code == 200
            collect(ws, is_event("ground_guidance", state="stopped"), 5.0)
            timer.wait(2)  # a round that was sending as it stopped has ended
            stopped = sent(api)
            timer.wait(60)  # over 0.5 s (GUIDANCE_HOLD_S) of its 10 ms rounds
            assert sent(api) == stopped
            assert api.put("/api/session/mode", json={"mode": "waypoint"}).status_code == 200
            collect(ws, is_event("ground_guidance", state="flying"), 5.0)
            wait_until(lambda: sent(api) > stopped + 5, 5, "the guidance's setpoints streaming again")

            # link loss: the setpoints stop; the vehicle that comes back is idle: not re-armed
            out = stop_sitl(sitl)
            assert "'position_target': 0," not in out and "'attitude_target': 0," not in out
            assert "'missions_completed': 0" in out and "'accepted': 0," not in out
            collect(ws, is_event("ground_guidance", state="paused"), 8.0)
            timer.wait(2)
            lost = sent(api)
            timer.wait(60)
            assert sent(api) == lost
            sitl = start_sitl(port, "--no-guidance")
            back = collect(ws, is_event("ground_guidance", state="stopped"), 30.0)
            assert any(m["type"] == "event" and m["kind"] == "link_restored" for m in back)
            assert back[-1]["data"]["level"] == "warning" and "idle" in back[-1]["data"]["reason"]
            assert api.delete("/api/session").status_code == 200

            # guidance "vehicle" against it: the mission is refused (409) and nothing changes
            r = api.post("/api/session", json={"source": "mavlink", "url": url})
            assert r.status_code == 201, r.text
            wait_until(lambda: api.get("/api/session").json()["link"]["link_ok"], 10, "the link up")
            r = api.post("/api/session/mission", json={"mission_id": mission_id})
            assert r.status_code == 409 and "MAV_MISSION_UNSUPPORTED" in r.text, r.text
            r = api.put("/api/session/mode", json={"mode": "waypoint"})  # the vehicle holds no mission
            assert r.status_code == 422 and "needs a mission" in r.text, r.text
            heartbeats = api.get("/api/session").json()["link"]["counters"]["heartbeats"]
            after = wait_until(lambda: (s := api.get("/api/session").json())["link"]["counters"]["heartbeats"]
                               > heartbeats and s, 5, "the vehicle's next HEARTBEAT")
            wait_until(lambda: api.get("/api/session").json()["samples"] > after["samples"], 5,
                       "a sample after that HEARTBEAT")
            status = api.get("/api/session").json()
            assert status["mode"] == "idle" and status["link"]["guidance"] == {"where": "vehicle"}
            assert api.delete("/api/session").status_code == 200
        out = stop_sitl(sitl)
        assert "'missions_failed': 1" in out and "'missions_completed': 0" in out
        print(f"ground guidance: mission flown in {flight_s:.1f} s, setpoints sent at {rate_hz:.1f} Hz")
    finally:
        if sitl.poll() is None:
            stop_sitl(sitl)


class StandInLink:
    """Records what the guidance hands the link."""

    def __init__(self) -> None:
        self.streamed: list[dict | None] = []

    def stream_guidance(self, setpoints):
        self.streamed.append(setpoints)


def flying_sample(t: float) -> dict:
    sample = circle_sample(t, "closed_loop")
    sample.update(north_m=t, east_m=0.0, down_m=-2.0, vn_mps=1.0, ve_mps=0.0, vd_mps=0.0, yaw_deg=0.0)
    return sample


def test_ground_guidance_steps_on_samples_pauses_on_link_loss_and_stops_when_the_vehicle_leaves():
    link, events = StandInLink(), []
    guidance = GroundGuidance(link, events.append)
    with pytest.raises(ValueError, match="mission"):
        guidance.start()
    with pytest.raises(ValueError, match="waypoints"):
        guidance.load([[0.0, 0.0, -2.0]], {})
    with pytest.raises(ValueError, match="kp_h"):
        guidance.load(WAYPOINTS, {"kp_h": -1})
    guidance.load(WAYPOINTS, {"u_d_mps": 0.8})
    sample = flying_sample(0.0)
    guidance.on_sample(sample, 0.0)
    assert link.streamed == [] and sample["mode"] == "closed_loop"  # not flying yet
    guidance.start()
    for k in range(5):
        sample = flying_sample(0.02 * k)
        guidance.on_sample(sample, 0.02 * k)
    assert len(link.streamed) == 5 and guidance.steps == 5
    last = link.streamed[-1]
    assert last["u_mps"] == 0.8 and last["height_m"] == pytest.approx(2.0, abs=0.01)
    assert sample["mode"] == "waypoint" and sample["wp_index"] == 1 and sample["u_d_mps"] == 0.8
    assert sample["yaw_d_deg"] == pytest.approx(last["yaw_deg"]) and sample["yaw_rate_d_dps"] is None
    assert sample["xtrack_m"] == pytest.approx(0.0, abs=1e-9)

    guidance.link_lost()
    assert link.streamed[-1] is None and events[-1]["state"] == "paused"
    guidance.on_sample(flying_sample(0.2), 0.2)
    assert link.streamed[-1] is None  # nothing stepped or sent while the link is down
    guidance.link_restored()
    resumed = flying_sample(5.0)
    resumed["down_m"] = -4.0
    guidance.on_sample(resumed, 5.0)
    assert link.streamed[-1]["height_m"] == pytest.approx(4.0, abs=0.01)  # from the current state
    assert [e.get("state") for e in events][-2:] == ["resumed", None]  # then waypoint 1 is reached
    assert events[-1]["kind"] == "waypoint_reached"

    guidance.vehicle_mode("closed_loop", "idle")
    assert not guidance.active and link.streamed[-1] is None
    assert events[-1]["state"] == "stopped" and events[-1]["level"] == "warning"
    guidance.link_lost()
    guidance.link_restored()
    assert events[-1]["state"] == "stopped"  # not re-armed
    incomplete = flying_sample(6.0)
    incomplete["north_m"] = None
    assert measurement(incomplete) is None


def test_bad_guidance_is_refused_naming_the_field(tmp_path, capsys):
    for args in (("serve", "--source", "mavlink:udpin:127.0.0.1:14550", "--guidance", "sky"),
                 ("serve", "--guidance", "ground")):
        with pytest.raises(SystemExit) as exc:
            main(list(args))
        assert exc.value.code == 2
        lines = capsys.readouterr().err.strip().splitlines()
        assert len(lines) == 1 and "guidance: " in lines[0]
    with LiveServer(tmp_path) as server, server.client() as api:
        r = api.post("/api/session", json={"source": "mavlink", "url": "udpin:127.0.0.1:14550", "guidance": "sky"})
        assert r.status_code == 422 and "guidance" in r.text
        assert api.get("/api/session").json()["active"] is False


def test_sitl_without_guidance_refuses_waypoint_and_has_no_guidance_settings():
    from flight.sitl import SitlVehicle

    vehicle = SitlVehicle(f"udpout:127.0.0.1:{free_udp_port()}", guidance=False)
    try:
        vehicle.waypoints = [tuple(w) for w in WAYPOINTS]  # even with waypoints somehow there
        assert vehicle._set_mode("waypoint") is False  # COMMAND_ACK MAV_RESULT_DENIED
        assert vehicle._set_mode("closed_loop") is True
        assert not any(name.startswith("HLC_") for name in vehicle._params())
        assert vehicle.endpoint.missions.uploads is False
        vehicle._setpoints({"height_m": 3.0}, 0.0)
        assert vehicle.setpoint_counts() == {"accepted": 1, "ignored": 0}
    finally:
        vehicle.close()
