"""Missions over REST: own JSON, QGroundControl .plan and QGC WPL 110 uploads, exports, flying one."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pymap3d
import pytest
import sqlalchemy as sa

from server.db.models import Mission as MissionRow
from tests.waiting import wait_until

pytestmark = pytest.mark.backends("sqlite", "postgresql")

HOME = (43.7735, -79.5019, 200.0)  # lat, lon, alt AMSL of the GPS base antenna
ORIGIN = {"origin_lat_deg": HOME[0], "origin_lon_deg": HOME[1], "origin_alt_m": HOME[2]}
SQUARE = [[0.0, 0.0, -4.0], [30.0, 0.0, -4.0], [30.0, 30.0, -5.0], [0.0, 30.0, -4.0]]
FIXTURES = Path(__file__).parents[1] / "fixtures" / "missions"


def _plan(items: list[dict]) -> str:
    """A .plan as QGroundControl writes one (fileType Plan, version 1, mission with SimpleItems)."""
    return json.dumps({
        "fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
        "geoFence": {"circles": [], "polygons": [], "version": 2}, "rallyPoints": {"points": [], "version": 2},
        "mission": {"version": 2, "firmwareType": 12, "vehicleType": 7, "cruiseSpeed": 1, "hoverSpeed": 1,
                    "plannedHomePosition": list(HOME), "items": items}})


def _waypoint(seq: int, north: float, east: float, height: float, command: int = 16) -> dict:
    lat, lon, _ = pymap3d.ned2geodetic(north, east, 0.0, *HOME)
    return {"type": "SimpleItem", "autoContinue": True, "command": command, "doJumpId": seq + 1, "frame": 3,
            "params": [0, 0, 0, None, lat, lon, height]}


def _count(api) -> int:
    return len(api.get("/api/missions").json())


def test_own_json_create_get_list_replace_delete(api):
    r = api.post("/api/missions", json={"name": "square", "waypoints": SQUARE, "guidance": "ghost", "u_d_mps": 0.8})
    assert r.status_code == 201, r.text
    mission_id = r.json()["id"]
    doc = api.get(f"/api/missions/{mission_id}").json()
    assert doc["waypoints"] == SQUARE and doc["guidance"] == "ghost" and doc["u_d_mps"] == 0.8
    assert any(m["id"] == mission_id and m["waypoints"] == 4 for m in api.get("/api/missions").json())
    r = api.put(f"/api/missions/{mission_id}", json={"name": "line", "waypoints": SQUARE[:2]})
    assert r.status_code == 200 and api.get(f"/api/missions/{mission_id}").json()["name"] == "line"
    assert api.delete(f"/api/missions/{mission_id}").status_code == 204
    assert api.get(f"/api/missions/{mission_id}").status_code == 404


def test_plan_upload_converts_about_the_origin_and_round_trips_to_a_centimetre(api):
    plan = _plan([_waypoint(i, n, e, -d) for i, (n, e, d) in enumerate(SQUARE)])
    r = api.post("/api/missions", params=ORIGIN, files={"file": ("field-day.plan", plan, "application/json")})
    assert r.status_code == 201, r.text
    doc = api.get(f"/api/missions/{r.json()['id']}").json()
    assert doc["name"] == "field-day"
    for got, want in zip(doc["waypoints"], SQUARE, strict=True):
        assert got == pytest.approx(want, abs=0.01)
    exported = api.get(f"/api/missions/{r.json()['id']}", params={"format": "plan"})
    assert exported.headers["content-disposition"].endswith('.plan"')
    assert json.loads(exported.text)["mission"]["vehicleType"] == 7
    again = api.post("/api/missions", files={"file": ("again.plan", exported.text, "application/json")})
    for got, want in zip(api.get(f"/api/missions/{again.json()['id']}").json()["waypoints"], SQUARE, strict=True):
        assert got == pytest.approx(want, abs=0.01)


def test_wpl_export_and_import_as_a_plain_body(api):
    mission_id = api.post("/api/missions", json={"name": "w", "waypoints": SQUARE, "origin": {
        "lat_deg": HOME[0], "lon_deg": HOME[1], "alt_m": HOME[2]}}).json()["id"]
    wpl = api.get(f"/api/missions/{mission_id}", params={"format": "wpl"}).text
    assert wpl.startswith("QGC WPL 110")
    r = api.post("/api/missions", content=wpl, headers={"Content-Type": "text/plain"})
    assert r.status_code == 201, r.text
    got = api.get(f"/api/missions/{r.json()['id']}").json()["waypoints"]
    assert [c for w in got for c in w] == pytest.approx([c for w in SQUARE for c in w], abs=0.01)


def test_export_without_any_origin_names_the_origin(api):
    mission_id = api.post("/api/missions", json={"name": "local", "waypoints": SQUARE}).json()["id"]
    r = api.get(f"/api/missions/{mission_id}", params={"format": "plan"})
    assert r.status_code == 422 and r.json()["detail"].startswith("origin")


def test_a_plan_with_items_the_airship_cannot_fly_is_refused_naming_each_with_the_fence(api):
    before = _count(api)
    items = [_waypoint(0, 0, 0, 4), _waypoint(1, 10, 0, 4, command=84), _waypoint(2, 20, 0, 4),
             _waypoint(3, 20, 0, 0, command=85)]  # NAV_VTOL_TAKEOFF and NAV_VTOL_LAND
    plan = json.loads(_plan(items))
    plan["geoFence"]["circles"] = [{"circle": {"center": list(HOME[:2]), "radius": -5}, "inclusion": True,
                                    "version": 1}]
    r = api.post("/api/missions", files={"file": ("bad.plan", json.dumps(plan), "application/json")})
    assert r.status_code == 422
    detail = r.json()["detail"]
    assert detail.startswith("mission.items: 3 item(s) the airship cannot fly: ")
    assert "mission.items[1]: MAV_CMD_NAV_VTOL_TAKEOFF" in detail and "mission.items[3]: MAV_CMD_NAV_VTOL_LAND" in detail
    assert "geoFence.circles[0]" in detail
    assert _count(api) == before


def test_an_upload_answers_its_conversion_report_and_the_stored_mission_keeps_it(api):
    plan = (FIXTURES / "qgc-commands.plan").read_text()
    r = api.post("/api/missions", files={"file": ("qgc-commands.plan", plan, "application/json")})
    assert r.status_code == 201, r.text
    report = r.json()["report"]
    assert len(report) == 11 and r.json()["waypoints"] == 7
    assert report[0] == {"label": "mission.items[0]", "command": "MAV_CMD_NAV_TAKEOFF", "became":
                         "climb to 15.0 m: waypoint 0", "flown": True, "notes": [], "inner": False}
    assert [e["flown"] for e in report].count(False) == 3  # the ROI and the camera's on and off
    doc = api.get(f"/api/missions/{r.json()['id']}").json()
    assert [i["became"] for i in doc["items"]] == [e["became"] for e in report]
    assert doc["holds_s"][2] == 10 and doc["leg_speeds_mps"][1] == 1.5
    exported = api.get(f"/api/missions/{r.json()['id']}", params={"format": "plan"}).json()
    assert [i["command"] for i in exported["mission"]["items"]] == [i["command"] for i in json.loads(plan)["mission"]["items"]]
    replaced = api.put(f"/api/missions/{r.json()['id']}", content=(FIXTURES / "ardupilot-circuit.waypoints").read_bytes(),
                       headers={"Content-Type": "text/plain"})
    assert replaced.status_code == 200 and replaced.json()["report"][4]["became"].startswith("loop back to waypoint 0")
    assert api.get(f"/api/missions/{r.json()['id']}").json()["loop_to"] == 0
    own = api.post("/api/missions", json={"name": "own", "waypoints": SQUARE})
    assert own.json()["report"] == [] and "items" not in api.get(f"/api/missions/{own.json()['id']}").json()


def test_100000_waypoints_are_refused_quickly_and_nothing_is_stored(api):
    before = _count(api)
    body = {"name": "huge", "waypoints": [[float(i), 0.0, -4.0] for i in range(100_000)]}
    started = time.monotonic()
    r = api.post("/api/missions", json=body)
    assert r.status_code == 422 and "100000 waypoints" in r.json()["detail"]
    assert time.monotonic() - started < 5.0
    assert _count(api) == before


def test_flying_a_stored_mission_switches_to_waypoint_mode(api, sim):
    mission_id = api.post("/api/missions", json={"name": "hop", "waypoints": [[0, 0, -2], [20, 0, -2]]}).json()["id"]
    assert api.post("/api/session/mission", json={"mission_id": 99999}).status_code == 404
    r = api.post("/api/session/mission", json={"mission_id": mission_id})
    assert r.status_code == 200, r.text
    def kinds() -> set[str]:
        return {e["kind"] for e in api.get(f"/api/flights/{sim['flight_id']}").json()["events"]}
    wait_until(lambda: {"mission", "mode"} <= kinds(), 10, "the flight's mission and mode events")
    rows = wait_until(lambda: [ln for ln in api.get(f"/api/flights/{sim['flight_id']}/log.csv",
                                                    params={"columns": "mode,wp_index"}).text.splitlines()
                               if ln.startswith("waypoint,")], 10, "a logged sample in waypoint mode")
    assert rows[-1] == "waypoint,1"
    status = api.get("/api/session").json()["mission"]
    assert status["id"] == mission_id and status["name"] == "hop"
    assert status["waypoints"] == [[0, 0, -2], [20, 0, -2]] and status["guidance"]["law"] == "dynamic"
    flight = wait_until(lambda: (f := api.get(f"/api/flights/{sim['flight_id']}").json())["mission_id"] and f,
                        10, "the flight's row to name its mission")
    assert flight["mission_id"] == mission_id and flight["mission_name"] == "hop"  # flown after the start


def test_a_stored_mission_the_controller_refuses_is_refused_in_one_line(api, sim, server):
    """A mission stored before the limits were checked at upload (u_d 6 m/s) answers one line."""
    mission_id = api.post("/api/missions", json={"name": "fast", "waypoints": [[0, 0, -2], [9, 0, -2]]}).json()["id"]
    with server.app.state.engine.begin() as conn:
        conn.execute(sa.update(MissionRow).where(MissionRow.id == mission_id).values(guidance={"u_d_mps": 6.0}))
    r = api.post("/api/session/mission", json={"mission_id": mission_id})
    assert r.status_code == 422 and r.json()["detail"].startswith("u_d_mps: ") and "\n" not in r.json()["detail"]


def test_a_missions_guidance_settings_do_not_carry_over_to_the_next_mission(api, sim):
    """Each mission flies with the operator's guidance settings (PUT gains `hlc`) and its own on
    top: a mission without settings of its own does not inherit the last mission's."""
    def mission(name, **settings):
        body = {"name": name, "waypoints": [[0, 0, -2], [12, 0, -2]], **settings}
        return api.post("/api/missions", json=body).json()["id"]

    def fly(mission_id):
        assert api.post("/api/session/mission", json={"mission_id": mission_id}).status_code == 200
        return api.get("/api/session/gains").json()["gains"]["hlc"]

    slow, plain = mission("slow", u_d_mps=0.3, switch_radius_m=10, guidance="ghost"), mission("plain")
    assert [fly(slow)[k] for k in ("u_d_mps", "switch_radius_m", "law")] == [0.3, 10, "ghost"]
    assert [fly(plain)[k] for k in ("u_d_mps", "switch_radius_m", "law")] == [1.0, 4.0, "dynamic"]
    assert api.put("/api/session/gains", json={"hlc": {"u_d_mps": 0.7}}).status_code == 200
    assert fly(slow)["u_d_mps"] == 0.3 and fly(plain)["u_d_mps"] == 0.7  # the operator's, kept
