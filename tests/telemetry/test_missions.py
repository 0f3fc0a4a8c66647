"""Missions: own JSON format, QGroundControl .plan and QGC WPL 110 import/export, round trips
to 1 cm, items the airship cannot fly reported, bad input rejected with a clear message."""

from __future__ import annotations

import copy
import json

import numpy as np
import pymap3d
import pytest

from telemetry.missions import (
    GeodeticOrigin,
    Mission,
    MissionError,
    export_mission,
    import_mission,
    load_mission,
    mission_to_json,
    mission_to_plan,
    mission_to_wpl,
    plan_to_mission,
    wpl_to_mission,
)

# The thesis' guidance test course (Table 4-10) about a base antenna in Calgary.
BASE = GeodeticOrigin(lat_deg=51.0797, lon_deg=-114.1283, alt_m=1110.0)
SQUARE = [[-20, -20, -4], [20, -20, -4], [20, 20, -4], [-20, 20, -4]]

# A plan as QGroundControl 4.x saves it (keys, nulls and layout of its Plan file format),
# written by hand: four waypoints in frame 3 about a planned home position near Zurich.
QGC_PLAN = """{
    "fileType": "Plan",
    "geoFence": {
        "circles": [
        ],
        "polygons": [
        ],
        "version": 2
    },
    "groundStation": "QGroundControl",
    "mission": {
        "cruiseSpeed": 15,
        "firmwareType": 12,
        "globalPlanAltitudeMode": 1,
        "hoverSpeed": 5,
        "items": [
            {
                "AMSLAltAboveTerrain": null,
                "Altitude": 10,
                "AltitudeMode": 1,
                "autoContinue": true,
                "command": 16,
                "doJumpId": 1,
                "frame": 3,
                "params": [
                    0,
                    0,
                    0,
                    null,
                    47.39774190,
                    8.54677940,
                    10
                ],
                "type": "SimpleItem"
            },
            {
                "AMSLAltAboveTerrain": null,
                "Altitude": 10,
                "AltitudeMode": 1,
                "autoContinue": true,
                "command": 16,
                "doJumpId": 2,
                "frame": 3,
                "params": [
                    0,
                    0,
                    0,
                    null,
                    47.39824190,
                    8.54677940,
                    10
                ],
                "type": "SimpleItem"
            },
            {
                "AMSLAltAboveTerrain": null,
                "Altitude": 12.5,
                "AltitudeMode": 1,
                "autoContinue": true,
                "command": 16,
                "doJumpId": 3,
                "frame": 3,
                "params": [
                    0,
                    0,
                    0,
                    null,
                    47.39824190,
                    8.54757940,
                    12.5
                ],
                "type": "SimpleItem"
            },
            {
                "AMSLAltAboveTerrain": null,
                "Altitude": 500,
                "AltitudeMode": 2,
                "autoContinue": true,
                "command": 16,
                "doJumpId": 4,
                "frame": 0,
                "params": [
                    0,
                    0,
                    0,
                    null,
                    47.39774190,
                    8.54757940,
                    500
                ],
                "type": "SimpleItem"
            }
        ],
        "plannedHomePosition": [
            47.3977419,
            8.5455938,
            487.989
        ],
        "vehicleType": 2,
        "version": 2
    },
    "rallyPoints": {
        "points": [
        ],
        "version": 2
    },
    "version": 1
}
"""

TAKEOFF = {"AMSLAltAboveTerrain": None, "Altitude": 50, "AltitudeMode": 1, "autoContinue": True,
           "command": 22, "doJumpId": 1, "frame": 3,
           "params": [15, 0, 0, None, 47.3985099, 8.5451002, 50], "type": "SimpleItem"}
SURVEY = {"TransectStyleComplexItem": {}, "complexItemType": "survey", "type": "ComplexItem",
          "version": 5, "polygon": [[47.39, 8.54], [47.40, 8.54], [47.40, 8.55]]}


def _plan_with(items=None, top=None, **mission_changes) -> str:
    """QGC_PLAN with other items, top-level keys or mission keys."""
    plan = json.loads(QGC_PLAN)
    if items is not None:
        plan["mission"]["items"] = items
    plan["mission"].update(mission_changes)
    plan.update(top or {})
    return json.dumps(plan)


def _qgc_items():
    return json.loads(QGC_PLAN)["mission"]["items"]


def _max_error(a, b) -> float:
    return float(np.abs(np.asarray(a, dtype=float) - np.asarray(b, dtype=float)).max())


def test_qgc_plan_imports_about_its_planned_home():
    mission = plan_to_mission(QGC_PLAN, name="zurich")
    assert mission.name == "zurich" and len(mission.waypoints) == 4
    assert mission.origin == GeodeticOrigin(lat_deg=47.3977419, lon_deg=8.5455938, alt_m=487.989)
    expected = [pymap3d.geodetic2ned(lat, lon, alt, 47.3977419, 8.5455938, 487.989)
                for lat, lon, alt in [(47.3977419, 8.5467794, 497.989),
                                      (47.3982419, 8.5467794, 497.989),
                                      (47.3982419, 8.5475794, 500.489),
                                      (47.3977419, 8.5475794, 500.0)]]  # frame 0: AMSL
    assert _max_error(mission.waypoints, expected) < 1e-6
    north, east, down = mission.waypoints[0]
    assert abs(north) < 1e-3 and 89 < east < 90 and -10.01 < down < -9.99  # 0.0012' east, 10 m up
    assert mission.guidance == "dynamic" and mission.switch_radius_m is None


def test_explicit_origin_overrides_the_planned_home():
    base = GeodeticOrigin(lat_deg=47.3977419, lon_deg=8.5467794, alt_m=480.0)
    mission = plan_to_mission(QGC_PLAN, origin=base)
    assert mission.origin == base
    # first waypoint is above the base: 487.989 + 10 - 480 m up
    assert _max_error(mission.waypoints[0], [0, 0, -17.989]) < 1e-6


@pytest.mark.parametrize("fmt", ["plan", "wpl", "json"])
def test_round_trip_keeps_every_waypoint_to_1_cm(fmt):
    rng = np.random.default_rng(11)
    ned = np.column_stack([rng.uniform(-800, 800, 200), rng.uniform(-800, 800, 200),
                           rng.uniform(-120, -0.5, 200)])
    mission = Mission(name="random course", waypoints=ned.tolist(), origin=BASE,
                      switch_radius_m=2.5, u_d_mps=1.2, guidance="ghost")
    text = export_mission(mission, fmt)
    back = import_mission(text, filename="course." + fmt)
    assert _max_error(back.waypoints, ned) < 0.01
    assert back.origin == BASE and back.switch_radius_m == 2.5
    if fmt == "json":
        assert back == mission  # exact, guidance settings included
    else:
        assert back.name == "course"


def test_exported_plan_is_an_airship_plan_qgroundcontrol_can_open():
    plan = json.loads(mission_to_plan(Mission(name="sq", waypoints=SQUARE, origin=BASE,
                                              switch_radius_m=3)))
    assert plan["fileType"] == "Plan" and plan["version"] == 1
    assert {"geoFence", "rallyPoints", "groundStation", "mission"} <= set(plan)
    mission = plan["mission"]
    assert mission["vehicleType"] == 7 and mission["version"] == 2  # MAV_TYPE_AIRSHIP
    assert {"firmwareType", "cruiseSpeed", "hoverSpeed", "plannedHomePosition"} <= set(mission)
    assert mission["plannedHomePosition"] == [BASE.lat_deg, BASE.lon_deg, BASE.alt_m]
    for i, item in enumerate(mission["items"]):
        assert (item["type"], item["command"], item["frame"], item["doJumpId"]) == \
            ("SimpleItem", 16, 3, i + 1)
        assert len(item["params"]) == 7 and item["params"][1] == 3
        assert item["Altitude"] == item["params"][6]
        assert 3.99 < item["params"][6] < 4.01  # 4 m above the base


def test_wpl_written_here_is_read_by_pymavlink(tmp_path):
    mission = Mission(name="sq", waypoints=SQUARE, origin=BASE)
    path = tmp_path / "sq.waypoints"
    path.write_text(mission_to_wpl(mission))
    from pymavlink import mavwp  # after telemetry.mavlink.dialect has chosen MAVLink 2

    loader = mavwp.MAVWPLoader()
    assert loader.load(str(path)) == 5  # home + 4 waypoints
    home = loader.wp(0)
    assert (home.x, home.y, home.z, home.frame) == (BASE.lat_deg, BASE.lon_deg, BASE.alt_m, 0)
    for i, (n, e, d) in enumerate(SQUARE, start=1):
        wp = loader.wp(i)
        assert (wp.command, wp.frame, wp.seq) == (16, 3, i)
        back = pymap3d.geodetic2ned(wp.x, wp.y, BASE.alt_m + wp.z,
                                    BASE.lat_deg, BASE.lon_deg, BASE.alt_m)
        assert _max_error(back, [n, e, d]) < 0.01


def test_wpl_saved_by_pymavlink_is_read_here(tmp_path):
    from pymavlink import mavwp  # after telemetry.mavlink.dialect has chosen MAVLink 2

    loader = mavwp.MAVWPLoader()
    MI = mavwp.mavutil.mavlink.MAVLink_mission_item_message
    rows = [(0, 0, 16, 51.0797, -114.1283, 1110.0), (1, 3, 16, 51.0799, -114.1283, 6.0),
            (2, 3, 16, 51.0799, -114.1280, 6.0), (3, 0, 16, 51.0797, -114.1280, 1118.0)]
    for seq, frame, cmd, lat, lon, alt in rows:
        loader.add(MI(0, 0, seq, frame, cmd, seq == 0, 1, 0, 0, 0, 0, lat, lon, alt))
    path = tmp_path / "pymavlink.waypoints"
    loader.save(str(path))
    mission = import_mission(path.read_bytes(), filename=path.name)
    assert mission.name == "pymavlink" and mission.origin == BASE
    expected = [pymap3d.geodetic2ned(lat, lon, alt + (1110.0 if frame == 3 else 0), 51.0797,
                                     -114.1283, 1110.0) for _, frame, _, lat, lon, alt in rows[1:]]
    assert _max_error(mission.waypoints, expected) < 1e-6
    assert -8.01 < mission.waypoints[2][2] < -7.99


def test_items_the_airship_cannot_fly_are_all_reported_at_once_with_the_fence():
    vtol = dict(_qgc_items()[1], command=84)  # MAV_CMD_NAV_VTOL_TAKEOFF
    unknown = dict(_qgc_items()[1], command=31999)
    local = dict(_qgc_items()[2], frame=1)  # MAV_FRAME_LOCAL_NED
    jump_nowhere = dict(_qgc_items()[0], command=177, frame=2, params=[42, 1, 0, 0, 0, 0, 0])
    jump_forwards = dict(_qgc_items()[0], command=177, frame=2, params=[4, 1, 0, 0, 0, 0, 0])
    plan = json.loads(_plan_with([TAKEOFF, vtol, unknown, local, jump_nowhere, jump_forwards,
                                  SURVEY, _qgc_items()[3]]))
    plan["geoFence"]["polygons"] = [{"inclusion": True, "polygon": [[47.39, 8.54]] * 3, "version": 1}]
    with pytest.raises(MissionError) as info:
        plan_to_mission(json.dumps(plan))
    message = str(info.value)
    assert message.startswith("mission.items: 7 item(s) the airship cannot fly: ")
    for part in ["mission.items[1]: MAV_CMD_NAV_VTOL_TAKEOFF (84): a navigation command",
                 "mission.items[2]: unknown command 31999",
                 "mission.items[3]: MAV_CMD_NAV_WAYPOINT in frame MAV_FRAME_LOCAL_NED (1)",
                 "mission.items[4]: DO_JUMP to item 42, which the mission does not have",
                 "mission.items[5]: DO_JUMP forwards (to mission.items[7])",
                 "mission.items[6]: ComplexItem 'survey' without inner Items",
                 "geoFence.polygons[0]"]:
        assert part in message
    assert "mission.items[0]" not in message and "\n" not in message


def test_unflyable_wpl_items_are_reported_with_their_lines():
    text = mission_to_wpl(Mission(name="sq", waypoints=SQUARE, origin=BASE))
    lines = text.splitlines()
    lines[2] = lines[2].replace("\t3\t16\t", "\t3\t85\t")  # VTOL land
    lines[4] = lines[4].replace("\t3\t16\t", "\t2\t16\t")  # a waypoint in the mission frame
    with pytest.raises(MissionError, match=r"^items: 2 item\(s\) the airship cannot fly: "
                       r"line 3 \(item 1\): MAV_CMD_NAV_VTOL_LAND \(85\): .*; "
                       r"line 5 \(item 3\): MAV_CMD_NAV_WAYPOINT in frame MAV_FRAME_MISSION \(2\)"):
        wpl_to_mission("\n".join(lines))


def test_long_lists_of_unflyable_items_are_counted():
    vtol = dict(_qgc_items()[1], command=84)
    with pytest.raises(MissionError, match=r"25 item\(s\).*; and 15 more$"):
        plan_to_mission(_plan_with([vtol] * 25))


def test_a_fence_is_kept_and_rally_points_are_ignored_in_the_report():
    plan = json.loads(QGC_PLAN)
    square = [[47.3970, 8.5450], [47.3990, 8.5450], [47.3990, 8.5490], [47.3970, 8.5490]]
    plan["geoFence"]["polygons"] = [{"inclusion": True, "polygon": square, "version": 1}]
    plan["rallyPoints"]["points"] = [[47.398, 8.546, 20]]
    mission = plan_to_mission(json.dumps(plan))
    assert len(mission.geofence.polygons) == 1 and mission.geofence.polygons[0].inclusion
    report = {r.label: r for r in mission.items}
    assert report["geoFence"].flown and "1 polygon(s)" in report["geoFence"].became
    assert not report["rallyPoints"].flown and report["rallyPoints"].became.startswith("ignored")
    again = plan_to_mission(mission_to_plan(mission))
    assert again.geofence == mission.geofence or _max_error(
        again.geofence.polygons[0].vertices, mission.geofence.polygons[0].vertices) < 0.01


def test_differing_acceptance_radii_switch_at_the_smallest_noted():
    mission = plan_to_mission(_plan_with([dict(i, params=[0, r, *i["params"][2:]])
                                          for i, r in zip(_qgc_items(), (2, 3, 2, 0))]))
    assert mission.switch_radius_m == 2
    assert "switches at the smallest, 2 m" in " ".join(mission.items[1].notes)


def _item_with_params(params):
    return [dict(_qgc_items()[0], params=params), _qgc_items()[1]]


@pytest.mark.parametrize("text, message", [
    ("{", "line 1 column 2: Expecting property name"),
    ('{"fileType": "Plan",\n "version": 1,\n "mission": {"items": [}}', "line 3 column 24"),
    ("[]", "(document): must be an object, got a list of 0"),
    (_plan_with(top={"fileType": "Mission"}), "fileType: must be 'Plan', got string 'Mission'"),
    (_plan_with(top={"version": 2}), "version: unsupported plan version 2"),
    (json.dumps({"fileType": "Plan", "version": 1}), "mission: is required"),
    (json.dumps({"fileType": "Plan", "version": 1, "mission": {"items": {}}}),
     "mission.items: must be a list, got an object"),
    (_plan_with([5]), "mission.items[0]: must be an object, got 5"),
    (_plan_with([_qgc_items()[0]]), "mission.items: expected at least 2 waypoints, got 1"),
    (_plan_with([dict(_qgc_items()[0], command="16")]),
     "mission.items[0].command: must be an integer, got string '16'"),
    (_plan_with(_item_with_params([0, 0, 0, None, 47.39, 8.54])),
     "mission.items[0].params: expected 7 values, got 6"),
    (_plan_with(_item_with_params([0, 0, 0, None, 123.4, 8.54, 10])),
     r"mission.items[0]: latitude must be within [-90, 90] degrees, got 123.4"),
    (_plan_with(_item_with_params([0, 0, 0, None, 47.39, -181, 10])),
     r"mission.items[0]: longitude must be within [-180, 180] degrees, got -181"),
    (_plan_with(_item_with_params([0, 0, 0, None, None, 8.54, 10])),
     r"mission.items[0]: latitude must be within [-90, 90] degrees, got NaN"),
    (_plan_with(_item_with_params([0, 0, 0, None, 47.39, 8.54, "10"])),
     "mission.items[0].params[6]: must be a number or null, got string '10'"),
    (_plan_with().replace("487.989", "NaN"),
     "mission.plannedHomePosition: altitude must be a finite number, got NaN"),
    (_plan_with(plannedHomePosition=[91, 8.5455938, 487.989]),
     "mission.plannedHomePosition: latitude must be within [-90, 90] degrees, got 91"),
    (_plan_with(plannedHomePosition=[47.39, 8.54]),
     "mission.plannedHomePosition: expected [lat, lon, alt], got a list of 2"),
    (_plan_with(plannedHomePosition=None), "origin: the file has no home position"),
    (_plan_with(_item_with_params([0, 0, 0, None, 47.3977419, 8.5467794, -3])),
     "mission.items: 1 item(s) the airship cannot fly: mission.items[0]: the waypoint is 3.00 m "
     "below the origin (D > 0)"),
    (_plan_with(top={"geoFence": [1]}), "geoFence: must be an object, got a list of 1"),
    (_plan_with(top={"rallyPoints": 5}), "rallyPoints: must be an object, got 5"),
    (_plan_with(top={"version": True}), "version: unsupported plan version true"),
    (_plan_with([dict(_qgc_items()[0], autoContinue="false"), _qgc_items()[1]]),
     "mission.items[0].autoContinue: must be true or false, got string 'false'"),
    (_plan_with(plannedHomePosition=[47.39, 8.54, 10**400]),
     "mission.plannedHomePosition: altitude must be a finite number, got Infinity"),
    (_plan_with(plannedHomePosition=[47.39, 8.54, 1e300]),
     "mission.plannedHomePosition.alt_m: must be <= 10000, got 1e+300"),
    (_plan_with(_item_with_params([0, 0, 0, None, 10**400, 8.54, 10])),
     r"mission.items[0]: latitude must be within [-90, 90] degrees, got Infinity"),
])
def test_bad_plans_are_rejected_with_a_clear_message(text, message):
    with pytest.raises(MissionError) as info:
        plan_to_mission(text)
    assert str(info.value).startswith(message)
    assert "\n" not in str(info.value)


def _wpl(*rows: str) -> str:
    return "\n".join(["QGC WPL 110", "0\t1\t0\t16\t0\t0\t0\t0\t51.0797\t-114.1283\t1110\t1", *rows])


GOOD_ROWS = ("1\t0\t3\t16\t0\t0\t0\t0\t51.0799\t-114.1283\t6\t1",
             "2\t0\t3\t16\t0\t0\t0\t0\t51.0799\t-114.1280\t6\t1")


@pytest.mark.parametrize("text, message", [
    ("QGC WPL 100\n", "line 1: expected 'QGC WPL 110', got 'QGC WPL 100'"),
    ("", "line 1: expected 'QGC WPL 110', got ''"),
    ("QGC WPL 110\n", "items: the file has no items"),
    (_wpl(GOOD_ROWS[0]), "items: expected at least 2 waypoints, got 1"),
    (_wpl(GOOD_ROWS[0], "2\t0\t3\t16\t0\t0\t0\t51.0799\t-114.1280\t6\t1"),
     "line 4: expected 12 tab-separated fields, got 11"),
    (_wpl(GOOD_ROWS[0], "2\t0\t3\tsixteen\t0\t0\t0\t0\t51.0799\t-114.1280\t6\t1"),
     "line 4: command must be an integer, got 'sixteen'"),
    (_wpl(GOOD_ROWS[0], "2\t0\t3\t16\t0\t0\t0\t0\t51.0799\tE114\t6\t1"),
     "line 4: longitude must be a number, got 'E114'"),
    (_wpl(GOOD_ROWS[0], "5\t0\t3\t16\t0\t0\t0\t0\t51.0799\t-114.1280\t6\t1"),
     "line 4: index 5, expected 2"),
    (_wpl(GOOD_ROWS[0], "2\t0\t3\t16\t0\t0\t0\t0\t-95\t-114.1280\t6\t1"),
     "line 4 (item 2): latitude must be within [-90, 90] degrees, got -95.0"),
    (_wpl(GOOD_ROWS[0], "2\t0\t3\t16\t0\t0\t0\t0\t51.0799\t-114.1280\tinf\t1"),
     "line 4 (item 2): altitude must be a finite number, got Infinity"),
    (_wpl(*GOOD_ROWS).replace("0\t1\t0\t16", "0\t1\t3\t16"),
     "line 2 (item 0): the home position must be in frame MAV_FRAME_GLOBAL (0), got frame 3"),
    (b"QGC WPL 110\n\xff\xfe", "not UTF-8 text"),
])
def test_bad_wpl_files_are_rejected_naming_the_line(text, message):
    with pytest.raises(MissionError) as info:
        wpl_to_mission(text)
    assert str(info.value).startswith(message)


def test_wpl_comments_blank_lines_and_spaces_are_accepted():
    text = _wpl("# first leg", "", "1 0 3 16 0 0 0 nan 51.0799 -114.1283 6 1", GOOD_ROWS[1])
    mission = wpl_to_mission(text)
    assert mission.origin == BASE and len(mission.waypoints) == 2


GOOD_JSON = {"name": "square", "waypoints": SQUARE, "guidance": "dynamic", "u_d_mps": 1.0,
             "switch_radius_m": 3, "origin": {"lat_deg": 51.0797, "lon_deg": -114.1283,
                                               "alt_m": 1110}}


def _json_with(key, value):
    doc = copy.deepcopy(GOOD_JSON)
    if value is ...:
        del doc[key]
    else:
        doc[key] = value
    return json.dumps(doc)


def test_the_ground_stations_json_export_reads_back():
    """GET /api/missions/{id} adds the record's id and times; reading the file back ignores them."""
    doc = {"id": 7, **GOOD_JSON, "created_at": "2026-12-15T14:00:00", "updated_at": "2026-12-15T14:00:00"}
    assert load_mission(json.dumps(doc)) == load_mission(json.dumps(GOOD_JSON))


def test_a_plan_written_here_keeps_its_guidance_law_and_speed_and_others_plans_do_not_set_them():
    mission = load_mission(_json_with("guidance", "ghost")).model_copy(update={"u_d_mps": 0.8})
    back = plan_to_mission(mission_to_plan(mission))
    assert (back.guidance, back.u_d_mps, back.switch_radius_m) == ("ghost", 0.8, 3)
    assert json.loads(QGC_PLAN)["mission"]["cruiseSpeed"] == 15  # a multirotor's, not ours
    assert (plan_to_mission(QGC_PLAN).guidance, plan_to_mission(QGC_PLAN).u_d_mps) == ("dynamic", None)


def test_own_format_round_trips_exactly():
    mission = load_mission(json.dumps(GOOD_JSON))
    assert mission.waypoints == SQUARE and mission.origin == BASE
    assert load_mission(mission_to_json(mission)) == mission
    bare = load_mission('{"name": "n", "waypoints": [[0, 0, 0], [1, 2, -3]]}')
    assert bare.origin is None and bare.guidance == "dynamic" and bare.u_d_mps is None


@pytest.mark.parametrize("text, message", [
    (_json_with("name", ...), "name: is required"),
    (_json_with("name", ""), "name: must have at least 1 character(s)"),
    (_json_with("name", "n" * 201), "name: must have at most 200 characters, got 201"),
    (_json_with("waypoints", [[0, 0, -1]]), "waypoints: expected at least 2 waypoints, got 1"),
    (_json_with("waypoints", [[0, 0, -1], [1, 1]]), "waypoints[1]: expected 3 values, got 2"),
    (_json_with("waypoints", [[0, 0, -1], [1, 1, 0.5]]), "waypoints[1]: D must be <= 0"),
    (_json_with("waypoints", [[0, 0, -1], [1, "1", -1]]),
     "waypoints[1][1]: must be a number, got string '1'"),
    (_json_with("waypoints", [[0, 0, -1], [1, float("nan"), -1]]),
     "waypoints[1][1]: must be a finite number, got NaN"),
    (_json_with("guidance", "carrot"), "guidance: must be one of 'dynamic' or 'ghost'"),
    (_json_with("u_d_mps", -1), "u_d_mps: must be > 0, got -1"),
    (_json_with("origin", {"lat_deg": 91, "lon_deg": 0, "alt_m": 0}),
     "origin.lat_deg: must be <= 90, got 91"),
    (_json_with("origin", {"lat_deg": 0, "lon_deg": -180.5, "alt_m": 0}),
     "origin.lon_deg: must be >= -180, got -180.5"),
    (_json_with("origin", {"lat_deg": 0, "lon_deg": 0}), "origin.alt_m: is required"),
    (_json_with("colour", "red"), "colour: unknown key"),
    ("not json", "line 1 column 1: Expecting value"),
    ("[" * 100_000, "lists or objects nested too deeply"),
    (_json_with("u_d_mps", 6), "u_d_mps: must be <= 5, got 6"),
    (_json_with("waypoints", [[5, 0, -3], [5, 0, -3], [9, 0, -3]]),
     "waypoints: waypoints 0 and 1 are the same point: a wayline needs a length"),
    (_json_with("switch_radius_m", 500), "switch_radius_m: must be <= 100, got 500"),
    (_json_with("waypoints", [[0, 0, -1], [1e300, 0, -1e300]]),
     "waypoints[1]: must be within 100000 m north and east of the origin and 10000 m above it"),
    (_json_with("origin", {"lat_deg": 0, "lon_deg": 0, "alt_m": 1e308}),
     "origin.alt_m: must be <= 10000, got 1e+308"),
])
def test_bad_own_format_is_rejected_naming_the_field(text, message):
    with pytest.raises(MissionError) as info:
        load_mission(text)
    assert str(info.value).startswith(message)


def test_export_without_an_origin_is_refused_and_an_origin_can_be_given():
    mission = Mission(name="local", waypoints=SQUARE)
    for fmt in ("plan", "wpl"):
        with pytest.raises(MissionError, match="^origin: the mission has no geodetic origin"):
            export_mission(mission, fmt)
        back = import_mission(export_mission(mission, fmt, origin=BASE))
        assert _max_error(back.waypoints, SQUARE) < 0.01


def _huge_file(fmt: str, n: int = 100_000) -> str:
    """n waypoints, the one in the middle broken: an error naming it would show that the
    items were validated before the size guard."""
    if fmt == "json":
        waypoints = [[float(i), 0.0, -5.0] for i in range(n)]
        waypoints[n // 2] = "broken"
        return json.dumps({"name": "huge", "waypoints": waypoints})
    if fmt == "plan":
        item = json.dumps(_qgc_items()[0])
        items = ",".join([item] * (n // 2) + ['"broken"'] + [item] * (n - n // 2 - 1))
        return _plan_with(["ITEMS"]).replace('"ITEMS"', items)
    rows = [f"{i}\t0\t3\t16\t0\t0\t0\t0\t51.08\t-114.13\t5\t1" for i in range(1, n + 1)]
    rows[n // 2] = "broken"
    return _wpl(*rows)


@pytest.mark.parametrize("fmt", ["json", "plan", "wpl"])
def test_100000_waypoints_are_rejected_before_any_per_waypoint_work(fmt):
    with pytest.raises(MissionError, match=r"^(waypoints|mission.items|items): 100000 "
                       r"(waypoints|items)\b.*, at most 1000 ?0? "):
        import_mission(_huge_file(fmt))


def test_the_size_guard_is_configurable():
    text = export_mission(Mission(name="sq", waypoints=SQUARE, origin=BASE), "plan")
    with pytest.raises(MissionError, match=r"^waypoints: more than 3 \(DO_JUMP repeats unrolled\), at most 3 allowed"):
        import_mission(text, max_waypoints=3)
    assert len(import_mission(text, max_waypoints=4).waypoints) == 4
