"""The session endpoints against a real server flying the simulator."""

from __future__ import annotations

import csv
import io

import pytest

from telemetry.columns import COLUMNS
from tests.waiting import wait_until


def _events(api, flight_id, kind):
    return [e for e in api.get(f"/api/flights/{flight_id}").json()["events"] if e["kind"] == kind]


@pytest.mark.backends("sqlite", "postgresql")
def test_start_status_stop_gives_a_completed_flight_with_its_samples(api, sim):
    assert sim["active"] and sim["source"] == "sim"
    flight_id = sim["flight_id"]
    status = wait_until(lambda: (s := api.get("/api/session").json())["samples"] >= 50 and s, 10, "50 samples")
    assert status["link"]["healthy"] and status["link"]["sample_age_s"] < 0.5
    assert status["loop"]["ticks"] > 25 and status["loop"]["jitter_p99_ms"] is not None
    assert api.get(f"/api/flights/{flight_id}").json()["status"] == "active"
    assert api.post("/api/session", json={"source": "sim"}).status_code == 409  # one at a time

    stopped = api.delete("/api/session").json()
    assert stopped == {"active": False, "flight_id": flight_id, "status": "completed"}
    flight = api.get(f"/api/flights/{flight_id}").json()
    assert flight["status"] == "completed" and flight["ended_at"] is not None
    assert [e["kind"] for e in flight["events"]][0] == "session_start"
    assert flight["events"][-1]["kind"] == "session_stop"
    rows = list(csv.DictReader(io.StringIO(api.get(f"/api/flights/{flight_id}/log.csv").text)))
    assert len(rows) == flight["sample_count"] >= 50
    assert list(rows[0]) == list(COLUMNS)
    times = [float(r["t_s"]) for r in rows]
    assert all(abs(b - a - 0.02) < 1e-9 for a, b in zip(times, times[1:]))  # every tick, in order
    assert api.get("/api/session").json() == {"active": False}
    assert api.delete("/api/session").status_code == 409


@pytest.mark.backends("sqlite", "postgresql")
def test_closed_loop_climbs_to_the_height_setpoint_and_mode_changes_are_events(api, sim, server):
    r = api.put("/api/session/mode", json={"mode": "closed_loop", "setpoints": {"height_m": 2.0}},
                headers={"X-Operator": "alice"})  # ignored: the event names the token
    assert r.status_code == 200, r.text
    api.put("/api/session/sim", json={"time_warp": 10})
    wait_until(lambda: api.get("/api/session").json()["t_s"] > 25, 20, "25 s of flight at 10x")
    rows = list(csv.DictReader(io.StringIO(api.get(f"/api/flights/{sim['flight_id']}/log.csv",
                                                   params={"columns": "t_s,mode,height_m,height_d_m"}).text)))
    last = rows[-1]
    assert last["mode"] == "closed_loop" and float(last["height_d_m"]) == 2.0
    assert abs(float(last["height_m"]) - 2.0) < 0.5
    mode = _events(api, sim["flight_id"], "mode")[-1]
    assert mode["data"]["from"] == "idle" and mode["data"]["to"] == "closed_loop"
    assert mode["operator"] == "admin"


def test_setpoints_apply_in_closed_loop_and_are_refused_elsewhere(api, sim):
    r = api.put("/api/session/setpoints", json={"yaw_deg": 30})
    assert r.status_code == 422 and "closed_loop" in r.json()["detail"]
    api.put("/api/session/mode", json={"mode": "closed_loop"})
    assert api.put("/api/session/setpoints", json={"yaw_deg": 30, "height_m": 3}).status_code == 200
    wait_until(lambda: _events(api, sim["flight_id"], "setpoints"), 10, "the setpoints event")
    rows = wait_until(lambda: [r for r in _csv(api, sim["flight_id"], "yaw_d_deg,height_d_m")
                               if r["yaw_d_deg"] and abs(float(r["yaw_d_deg"]) - 30) < 1e-9],
                      10, "a logged sample with the 30 deg yaw setpoint")
    assert float(rows[-1]["height_d_m"]) == 3.0


def _csv(api, flight_id, columns):
    return list(csv.DictReader(io.StringIO(api.get(f"/api/flights/{flight_id}/log.csv",
                                                   params={"columns": columns}).text)))


@pytest.mark.backends("sqlite", "postgresql")
def test_gains_round_trip_are_atomic_and_logged_with_old_and_new(api, sim):
    doc = api.get("/api/session/gains").json()
    assert doc["gains"]["height"] == {"P": 0.7, "I": 0.05, "D": 1.5}
    assert set(doc["presets"]) >= {"retuned", "as_in_8"} and "hlc" in doc["gains"]
    r = api.put("/api/session/gains", json={"height": {"P": 0.5}, "hlc": {"kp_chi": 0.2}})
    assert r.status_code == 200, r.text
    assert r.json()["gains"]["height"]["P"] == 0.5 and r.json()["gains"]["hlc"]["kp_chi"] == 0.2
    change = wait_until(lambda: _events(api, sim["flight_id"], "gains"), 10, "the gains event")[-1]
    assert {"loop": "height", "term": "P", "old": 0.7, "new": 0.5} in change["data"]["changes"]
    assert change["operator"] == "admin"
    # one bad value anywhere: nothing of the update applies
    bad = api.put("/api/session/gains", json={"roll": {"P": 0.03}, "hlc": {"kp_chi": 99}})
    assert bad.status_code == 422 and "hlc.kp_chi" in bad.json()["detail"]
    after = api.get("/api/session/gains").json()["gains"]
    assert after["roll"]["P"] == 0.02 and after["hlc"]["kp_chi"] == 0.2


def test_iterms_set_and_reset(api, sim):
    assert api.post("/api/session/iterms", json={"height": 1.5}).status_code == 200
    assert api.post("/api/session/iterms", json={"height": 99}).status_code == 422
    assert api.post("/api/session/iterms", json={"nose": 1}).json()["detail"].startswith("nose:")
    assert api.post("/api/session/iterms", json={}).status_code == 200
    events = wait_until(lambda: len(ev := _events(api, sim["flight_id"], "i_terms")) == 2 and ev,
                        10, "both i_terms events")
    assert events[0]["data"]["values"] == {"height": 1.5}
    assert events[1]["data"]["values"]["height"] == 6.91 / 4


def test_pause_resume_and_time_warp(api, sim):
    """Over REST against the live loop; the exact rates at a time warp are test_session_loop's (a fake clock)."""
    assert api.put("/api/session/sim", json={"paused": True}).json()["paused"] is True  # applied at a tick
    s0 = api.get("/api/session").json()
    s1 = wait_until(lambda: (s := api.get("/api/session").json())["loop"]["ticks"] >= s0["loop"]["ticks"] + 25 and s,
                    10, "25 ticks of the loop while paused")
    assert (s1["t_s"], s1["samples"]) == (s0["t_s"], s0["samples"])  # paused: no samples
    assert api.put("/api/session/sim", json={"paused": False, "time_warp": 5}).status_code == 200
    s0 = api.get("/api/session").json()
    s1 = wait_until(lambda: (s := api.get("/api/session").json())["t_s"] >= s0["t_s"] + 1.0 and s,
                    10, "1 s more of flight at 5x")
    assert s1["warp"] == 5.0
    ticks = s1["loop"]["ticks"] - s0["loop"]["ticks"]
    assert ticks <= 25, ticks  # 1 s of flight in 10 ticks of 20 ms at 5x (50 at 1x; a late tick steps more)
    assert api.put("/api/session/sim", json={"time_warp": 21}).status_code == 422
    assert api.put("/api/session/sim", json={"wind": {"speed_mps": 2, "from_deg": 90}}).status_code == 200
    wind = wait_until(lambda: (r := _csv(api, sim["flight_id"], "wind_e_mps")) and r[-1]["wind_e_mps"]
                      and float(r[-1]["wind_e_mps"]) < -1.9, 10, "the logged wind to blow from the east at 2 m/s")
    assert wind
    assert api.put("/api/session/sim", json={"wind": {"gust_sigma_mps": 0.2}}).status_code == 200
    assert api.get("/api/session").json()["sim"] == {  # the keys not given kept their values
        "preset": "mk2", "sensors": "ideal",
        "wind": {"speed_mps": 2.0, "from_deg": 90.0, "gust_sigma_mps": 0.2}}


def test_read_only_endpoints_need_no_token_and_mutating_ones_do(server, sim):
    with server.client(token=None) as anon, server.client(token="wrong") as wrong:
        assert anon.get("/api/session").json()["active"] is True
        assert anon.get("/api/flights").status_code == 200
        for client in (anon, wrong):
            r = client.put("/api/session/mode", json={"mode": "idle"})
            assert r.status_code == 401 and "token" in r.json()["detail"]
            assert client.delete("/api/session").status_code == 401
        assert anon.get("/api/session").json()["active"] is True  # nothing changed


def test_saturated_thrusters_raise_a_warning_event_and_clear_it(api, sim):
    api.put("/api/session/mode", json={"mode": "manual", "thrust_n": [10, 10, 10, 10], "servo_deg": [0, 0, 0, 0]})
    raised = wait_until(lambda: [e for e in _events(api, sim["flight_id"], "warning") if e["data"]["active"]],
                        10, "a warning raised")
    assert raised[0]["data"]["code"] == "thrust_saturation" and "thruster 1, 2, 3, 4" in raised[0]["data"]["message"]
    assert api.get("/api/session").json()["warnings"] == [raised[0]["data"]["message"]]
    api.put("/api/session/mode", json={"mode": "manual", "thrust_n": [1, 1, 1, 1], "servo_deg": [0, 0, 0, 0]})
    cleared = wait_until(lambda: [e for e in _events(api, sim["flight_id"], "warning") if not e["data"]["active"]],
                         10, "the warning cleared")
    assert cleared[0]["data"]["code"] == "thrust_saturation"
    assert cleared[0]["t_s"] - raised[0]["t_s"] >= 0.5


@pytest.mark.backends("sqlite", "postgresql")
def test_the_log_clock_is_the_tick_grid_and_each_event_lands_on_its_sample(api, sim):
    flight_id = sim["flight_id"]
    wait_until(lambda: api.get("/api/session").json()["samples"] > 10, 10, "10 samples")
    api.put("/api/session/mode", json={"mode": "closed_loop", "setpoints": {"height_m": 2.0}})
    mission = api.post("/api/missions", json={"name": "L", "waypoints": [[0, 0, -2], [6, 0, -2], [6, 6, -2]]})
    api.put("/api/session/sim", json={"time_warp": 20})  # 20 controller ticks per loop tick
    wait_until(lambda: api.get("/api/session").json()["mode"] == "closed_loop", 10,
               "a sample in closed loop before the mission")
    assert api.post("/api/session/mission", json={"mission_id": mission.json()["id"]}).status_code == 200
    wait_until(lambda: _events(api, flight_id, "mission_complete"), 30, "the mission_complete event")
    api.delete("/api/session")

    rows = list(csv.DictReader(io.StringIO(api.get(f"/api/flights/{flight_id}/log.csv",
                                                   params={"columns": "t_s,mode,wp_index"}).text)))
    first = {}  # (mode, target waypoint) -> the time of its first sample
    for row in rows:
        first.setdefault((row["mode"], row["wp_index"]), float(row["t_s"]))
    events = {}  # kind -> the time of its first event
    for e in api.get(f"/api/flights/{flight_id}").json()["events"]:
        events.setdefault(e["kind"], e["t_s"])
    assert events["mode"] == first[("closed_loop", "")]  # an operator's command: its first sample
    assert events["mission"] == first[("waypoint", "1")]
    assert events["waypoint_reached"] == first[("waypoint", "2")]  # the tick it happened on, at 20x
    assert events["session_stop"] == float(rows[-1]["t_s"])  # no sample after it
    flight = api.get(f"/api/flights/{flight_id}").json()
    assert flight["duration_s"] == round((len(rows) - 1) * 0.02, 9)  # on the grid, not a running sum
    t = events["waypoint_reached"]
    one = api.get(f"/api/flights/{flight_id}/log.csv", params={"columns": "t_s", "t_from": t, "t_to": t})
    assert one.text.splitlines()[1:] == [f"{t:.10g}"]  # a time filter finds its tick
