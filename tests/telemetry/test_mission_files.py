"""Mission files in the forms QGroundControl and ArduPilot publish (tests/fixtures/missions, see its
README): each imports with the conversion the airship can fly, exports back to the items it came
with, is read by pymavlink's mavwp, and is flown in the simulator to its end (compiled: well under a
second each)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pymap3d
import pytest

from flight.compiled import LOG_FIELDS
from flight.flight import Flight
from flight.modes import mission_options
from telemetry.missions import (
    FileItem,
    GeodeticOrigin,
    Mission,
    MissionError,
    export_mission,
    has_timeline,
    import_mission,
    items_to_mission,
    load_mission,
    timeline_items,
    wpl_to_mission,
)

FIXTURES = Path(__file__).parents[1] / "fixtures" / "missions"
ORIGIN_TUPLE = (51.0797, -114.1283, 1110.0)
ORIGIN = GeodeticOrigin(lat_deg=ORIGIN_TUPLE[0], lon_deg=ORIGIN_TUPLE[1], alt_m=ORIGIN_TUPLE[2])
FILES = ["qgc-commands.plan", "qgc-survey-fence.plan", "ardupilot-jump.waypoints", "ardupilot-circuit.waypoints"]


def _load(name: str) -> Mission:
    return import_mission((FIXTURES / name).read_bytes(), name)


def _by_label(mission: Mission) -> dict:
    return {r.label: r for r in mission.items}


def _item_tuples(mission: Mission) -> list[tuple]:
    """The simple items: command, frame, params (null as None, positions rounded to ~1 cm)."""
    out = []
    for r in mission.items:
        if r.command is None:
            continue
        p = [None if v is None else round(v, 7 if 4 <= k <= 5 and r.frame != 2 else 2)
             for k, v in enumerate(r.params)]
        out.append((r.command, r.frame, tuple(p), r.auto_continue))
    return out


def test_the_wpl_files_have_crlf_line_endings_and_a_home_row():
    for name in FILES[2:]:
        raw = (FIXTURES / name).read_bytes()
        assert raw.startswith(b"QGC WPL 110\r\n0\t1\t0\t16\t") and raw.count(b"\r\n") == raw.count(b"\n")


def test_qgc_commands_become_climb_holds_speeds_and_a_landing():
    m = _load("qgc-commands.plan")
    items = _by_label(m)
    assert len(m.waypoints) == 7 and m.origin == m.home and m.loop_to is None
    assert m.waypoints[0] == pytest.approx([0, 0, -15], abs=1e-6)  # TAKEOFF at home, 15 m up
    assert m.waypoints[-1][2] == 0.0 and m.waypoints[-1][:2] == pytest.approx([-5, 5], abs=0.01)  # LAND
    assert m.holds_s == [0, 0, 10, 0, 0, 0, 0]  # LOITER_TIME 10 s at waypoint 2
    assert m.leg_speeds_mps == [None] + [1.5] * 6  # DO_CHANGE_SPEED after waypoint 1
    assert items["mission.items[3]"].became == "kept, not flown" and not items["mission.items[3]"].flown  # ROI
    assert items["mission.items[5]"].became.startswith("waypoint, flown straight")  # spline
    assert "taken above home" in items["mission.items[7]"].notes[0] and m.waypoints[4][2] == pytest.approx(-12, abs=0.01)
    assert items["mission.items[8]"].notes == ["null altitude: the altitude of the waypoint before"]
    assert m.waypoints[5][2] == pytest.approx(m.waypoints[4][2], abs=1e-3)


def test_a_survey_flies_its_inner_items_and_the_fence_is_kept():
    m = _load("qgc-survey-fence.plan")
    items = _by_label(m)
    survey = items["mission.items[1]"]
    assert survey.command is None and survey.complex_item["complexItemType"] == "survey"
    assert survey.waypoints == [1, 2, 3, 4, 5, 6] and len(m.waypoints) == 8
    inner = [r for r in m.items if r.inner]
    assert len(inner) == 12 and [r.flown for r in inner] == [True, False] * 6  # waypoints, camera triggers
    assert m.waypoints[-1] == pytest.approx([0, 0, -20], abs=1e-3)  # RTL: home at the altitude before
    fence = m.geofence
    assert [p.inclusion for p in fence.polygons] == [True, False] and [c.inclusion for c in fence.circles] == [True, False]
    assert fence.circles[0].radius_m == 120 and fence.circles[0].center == pytest.approx([20, 25], abs=0.01)
    assert not items["rallyPoints"].flown and items["geoFence"].flown


def test_a_counted_jump_is_unrolled_and_a_jump_for_ever_is_a_loop():
    m = _load("ardupilot-jump.waypoints")
    assert len(m.waypoints) == 12 and m.loop_to is None
    assert m.waypoints[0] == pytest.approx([0, 0, -10], abs=1e-6)  # TAKEOFF at 0/0: above home
    assert m.waypoints[1:4] == m.waypoints[4:7] == m.waypoints[7:10]  # items 3-5, three times
    assert m.holds_s[3::3][:3] == [5, 5, 5] and set(m.leg_speeds_mps) == {1.5}
    assert m.waypoints[10] == pytest.approx([0, 0, m.waypoints[9][2]], abs=1e-6)  # RTL
    assert m.waypoints[11][2] == 0.0 and m.waypoints[11][:2] == m.waypoints[10][:2]  # LAND here
    circuit = _load("ardupilot-circuit.waypoints")
    assert len(circuit.waypoints) == 4 and circuit.loop_to == 0
    last = circuit.items[-1]
    assert not last.flown and "never reached" in last.became


@pytest.mark.parametrize("name", FILES)
@pytest.mark.parametrize("fmt", ["plan", "wpl", "json"])
def test_read_export_read_gives_the_same_items_and_waypoints(name, fmt):
    m = _load(name)
    again = import_mission(export_mission(m, fmt), f"again.{fmt}") if fmt != "json" else load_mission(
        export_mission(m, "json"))
    assert np.abs(np.array(again.waypoints) - np.array(m.waypoints)).max() < 0.01
    assert (again.holds_s, again.leg_speeds_mps, again.loop_to) == (m.holds_s, m.leg_speeds_mps, m.loop_to)
    if fmt == "wpl" and name.endswith(".plan"):  # WPL numbers DO_JUMP by seq, not doJumpId
        assert [t[:2] for t in _item_tuples(again)] == [t[:2] for t in _item_tuples(m)]
    else:
        assert _item_tuples(again) == _item_tuples(m)
    if fmt == "json" or name.endswith(fmt if fmt == "plan" else ".waypoints"):  # labels name the file's lines
        kept = [r.became for r in m.items if fmt == "json" or r.label != "rallyPoints"]  # ignored: not written
        assert [r.became for r in again.items] == kept


@pytest.mark.parametrize("name", FILES)
def test_pymavlink_reads_each_exported_wpl_with_the_same_items(name, tmp_path):
    from pymavlink import mavwp  # after telemetry.mavlink.dialect has chosen MAVLink 2

    m = _load(name)
    path = tmp_path / "export.waypoints"
    path.write_text(export_mission(m, "wpl"))
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(path)) == 1 + sum(r.command is not None for r in m.items)
    home = loader.wp(0)
    assert (home.seq, home.frame, home.current) == (0, 0, 1)
    assert (home.x, home.y, home.z) == pytest.approx((m.home.lat_deg, m.home.lon_deg, m.home.alt_m), abs=1e-7)
    ours = wpl_to_mission(path.read_text())
    for k, (record, got) in enumerate(zip([r for r in ours.items], [loader.wp(i) for i in range(1, loader.count())]), 1):
        assert (got.seq, got.command, got.frame, bool(got.autocontinue)) == (k, record.command, record.frame,
                                                                              record.auto_continue)
        theirs = [got.param1, got.param2, got.param3, got.param4, got.x, got.y, got.z]
        for a, b in zip(theirs, record.params):
            assert (math.isnan(a) and b is None) or a == pytest.approx(b, abs=1e-7)


def test_an_edited_mission_exports_its_waypoints_with_their_timeline():
    m = _load("ardupilot-jump.waypoints")
    moved = m.model_copy(update={"waypoints": [[n + 1.0, e, d] for n, e, d in m.waypoints]})
    for fmt in ("plan", "wpl"):
        again = import_mission(export_mission(moved, fmt), f"edited.{fmt}")
        assert np.abs(np.array(again.waypoints) - np.array(moved.waypoints)).max() < 0.01
        assert (again.holds_s, again.leg_speeds_mps) == (m.holds_s, m.leg_speeds_mps)
        assert {r.name for r in again.items} == {"MAV_CMD_NAV_WAYPOINT", "MAV_CMD_DO_CHANGE_SPEED"}
    circuit = _load("ardupilot-circuit.waypoints")
    edited = circuit.model_copy(update={"waypoints": circuit.waypoints[:3] + [[-25.0, -25.0, -15.0]]})
    assert import_mission(export_mission(edited, "wpl"), "loop.waypoints").loop_to == 0


def _fly(mission: Mission, limit_s: float, timeline: bool = True) -> tuple[bool, list[int], np.ndarray]:
    """Fly the mission in the simulator with its timeline and fence (flight.modes.mission_options;
    `timeline` False: its waypoints alone) until the guidance is done, or a loop is back at its first
    waypoint, or `limit_s` has passed: whether it got there, the waypoints it aimed at in order, and
    each second's target, mean forward speed u and last position [N, E, D]."""
    flight = Flight()
    flight.command("waypoint", **(mission_options(mission) if timeline else {"waypoints": mission.waypoints}))
    targets: list[int] = []
    seconds = []
    u_col, n_col = LOG_FIELDS.index("u_mps"), LOG_FIELDS.index("north_m")
    while flight.t < limit_s:
        rows = flight.fly_compiled(50)  # 1 s: no target is passed unseen
        status = flight.controller.status()
        seconds.append([status["wp_index"], rows[:, u_col].mean(), *rows[-1, n_col:n_col + 3]])
        if not targets or targets[-1] != status["wp_index"]:
            targets.append(status["wp_index"])
        looped = mission.loop_to is not None and targets[-2:] == [len(mission.waypoints) - 1, mission.loop_to]
        if status["mission_complete"] or looped:
            return True, targets, np.array(seconds)
    return False, targets, np.array(seconds)


@pytest.mark.parametrize("name, limit_s", [("qgc-commands.plan", 600), ("qgc-survey-fence.plan", 900),
                                           ("ardupilot-jump.waypoints", 1200), ("ardupilot-circuit.waypoints", 900)])
def test_each_file_is_flown_to_its_end_in_the_simulator_with_its_speeds_and_holds(name, limit_s):
    mission = _load(name)
    done, targets, seconds = _fly(mission, limit_s)
    assert done, f"not done after {limit_s} s: aimed at {targets}"
    end = list(range(1, len(mission.waypoints)))  # the first wayline leads from waypoint 0 to 1
    assert targets == (end + [mission.loop_to] if mission.loop_to is not None else end)
    for i, hold in enumerate(mission.holds_s or []):  # once at the waypoint (6 m), held there for its hold
        at = (seconds[:, 0] == i) & (np.linalg.norm(seconds[:, 2:] - mission.waypoints[i], axis=1) < 6.0)
        if hold > 0:
            arrivals = np.flatnonzero(at & ~np.r_[False, at[:-1]])
            assert all(np.all(seconds[a:a + int(hold) - 1, 0] == i) for a in arrivals) and len(arrivals), (i, hold)
    if mission.leg_speeds_mps:  # DO_CHANGE_SPEED's faster legs are flown faster than without them
        plain = _fly(mission, limit_s, timeline=False)[2]
        moving = np.abs(seconds[:, 1]) > 0.2
        assert np.median(seconds[moving, 1]) > np.median(plain[:, 1]) + 0.2


def _item(label, command, frame=3, params=(0, 0, 0, 0), n_e=(0.0, 0.0), alt=10.0, jump_id=None):
    """A FileItem at n_e metres about ORIGIN (0/0 latitude-longitude when n_e is None: "here")."""
    lat, lon = (0.0, 0.0) if n_e is None else pymap3d.ned2geodetic(n_e[0], n_e[1], 0.0, *ORIGIN_TUPLE)[:2]
    return FileItem(label, command, frame, tuple(float(p) for p in params), float(lat), float(lon), alt,
                    jump_id=jump_id)


def test_items_to_mission_converts_an_upload_as_the_sitl_gives_it():
    items = [_item("item 1", 22, n_e=None, alt=8), _item("item 2", 178, 2, (1, 9, -1, 0), None, 0),
             _item("item 3", 16, n_e=(20, 0), alt=8), _item("item 4", 93, 2, (4, -1, -1, -1), None, 0),
             _item("item 5", 17, n_e=(20, 20), alt=math.nan), _item("item 6", 178, 2, (1, -2, -1, 0), None, 0),
             _item("item 7", 16, n_e=(20, 20.001), alt=8), _item("item 8", 16, n_e=(0, 20), alt=8)]
    m = items_to_mission(items, ORIGIN, "upload")
    assert [round(c, 3) for w in m.waypoints for c in w] == [0, 0, -8, 20, 0, -8, 20, 20, -8, 0, 20, -8]
    assert m.holds_s == [0, 4, 0, 0] and m.leg_speeds_mps == [5.0, 5.0, None, None]
    notes = {r.label: r.notes for r in m.items}
    assert notes["item 2"] == ["9 m/s limited to 5 m/s (the guidance' limit)"]
    assert notes["item 5"] == ["null altitude: the altitude of the waypoint before"]
    assert notes["item 7"] == ["at the point of the waypoint before: merged into it"]
    assert [r.waypoints for r in m.items] == [[0], [], [1], [1], [2], [], [2], [3]]


@pytest.mark.parametrize("name", FILES)
def test_an_upload_of_a_missions_timeline_items_converts_back_to_the_same_flight(name):
    """What the ground station uploads to a vehicle flying its own guidance (timeline_items), read
    back as the SITL reads an upload (flight.sitl.file_items, items_to_mission)."""
    from flight.sitl import file_items

    m = _load(name)
    o = m.origin
    items = timeline_items(m, o)
    back = items_to_mission(file_items(items, (o.lat_deg, o.lon_deg, o.alt_m)), o, "upload")
    assert np.allclose(back.waypoints, m.waypoints, rtol=0, atol=0.01)
    assert (back.holds_s, back.leg_speeds_mps, back.loop_to) == (m.holds_s, m.leg_speeds_mps, m.loop_to)
    assert has_timeline(m) == (name != "qgc-survey-fence.plan")  # the survey flies its waypoints only


def test_a_first_null_altitude_takes_the_next_one_and_without_one_is_refused():
    m = items_to_mission([_item("a", 16, n_e=(0, 0), alt=math.nan), _item("b", 16, n_e=(10, 0), alt=6)], ORIGIN, "x")
    assert m.waypoints[0][2] == pytest.approx(-6, abs=1e-3) and "after" in m.items[0].notes[0]
    with pytest.raises(MissionError, match="^a: null altitude and no waypoint in the same frame"):
        items_to_mission([_item("a", 16, alt=math.nan), _item("b", 16, frame=0, n_e=(10, 0), alt=6)], ORIGIN, "x")
