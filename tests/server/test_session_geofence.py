"""A stored mission's timeline and geofence flown by the simulator session: the breach is an
event and a warning until the mode changes."""

from __future__ import annotations

from tests.waiting import wait_until

FENCED = {"name": "fenced", "waypoints": [[0, 0, -3], [0, 40, -3]], "holds_s": [0, 0],
          "geofence": {"polygons": [{"inclusion": True, "vertices": [[-20, -20], [20, -20], [20, 15], [-20, 15]]}],
                       "circles": []}}


def _events(api, flight_id, kind):
    return [e for e in api.get(f"/api/flights/{flight_id}").json()["events"] if e["kind"] == kind]


def test_a_fenced_mission_holds_inside_with_a_breach_event_and_warning_until_the_mode_changes(api, sim):
    mission = api.post("/api/missions", json=FENCED)
    assert mission.status_code == 201, mission.text
    assert api.post("/api/session/mission", json={"mission_id": mission.json()["id"]}).status_code == 200
    api.put("/api/session/sim", json={"time_warp": 10})
    flight = sim["flight_id"]
    breach = wait_until(lambda: _events(api, flight, "geofence_breach"), 60, "the geofence breach event")[0]
    assert breach["data"]["fence"] == "inclusion polygon 0"
    assert breach["data"]["hold_at"][1] < 15.0
    warning = wait_until(lambda: [e for e in _events(api, flight, "warning") if e["data"]["code"] == "geofence_breach"],
                         20, "the breach warning")[0]
    assert warning["data"]["active"] and "geofence breach (inclusion polygon 0)" in warning["data"]["message"]
    status = api.get("/api/session").json()
    assert any("geofence breach" in w for w in status["warnings"])
    t_breach = status["t_s"]
    wait_until(lambda: api.get("/api/session").json()["t_s"] > t_breach + 20, 30, "20 s more of flight")
    east = api.get(f"/api/flights/{flight}/log.csv", params={"columns": "east_m"}).text.split()[1:]
    assert max(float(e) for e in east if e) < 15.0  # held inside the fence
    assert api.put("/api/session/mode", json={"mode": "closed_loop"}).status_code == 200
    cleared = wait_until(lambda: [e for e in _events(api, flight, "warning")
                                  if e["data"]["code"] == "geofence_breach" and not e["data"]["active"]],
                         20, "the breach warning cleared")
    assert cleared[0]["data"]["message"].startswith("cleared: geofence breach")
