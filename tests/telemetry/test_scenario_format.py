"""Scenario documents: the example of scenario-format.md loads; every bad-input rule is enforced
with one line naming the key path."""

from __future__ import annotations

import copy
import json

import pytest

from telemetry.scenario import ClosedLoopPhase, ManualPhase, ScenarioError, WaypointPhase, load_scenario, parse_scenario

# The example of shared/spec/scenario-format.md, verbatim.
SPEC_EXAMPLE = """{
  "name": "drop test from 12 m",
  "duration_s": 70,
  "seed": 1,
  "preset": "mk2",
  "params": {"k_omega": 4.42},
  "sensors": "ideal",
  "wind": {"speed_mps": 0.0, "from_deg": 0.0, "gust": null},
  "initial": {"north_m": 0, "east_m": 0, "height_m": 0.5, "yaw_deg": 0},
  "phases": [
    {"at_s": 0,  "mode": "closed_loop",
     "setpoints": {"roll_deg": 0, "pitch_deg": 0, "yaw_deg": 0, "u_mps": 0, "height_m": 12}},
    {"at_s": 50, "mode": "manual", "thrust_n": [0, 0, 0, 0], "servo_deg": [0, 0, 0, 0]}
  ]
}"""

FULL = {
    "name": "every key",
    "duration_s": 120,
    "dt_s": 0.05,
    "seed": 7,
    "preset": "flight-2012-04-15",
    "params": {"k_omega": 4.42, "J": [1.0, 2.0, 3.0]},
    "gains": {"roll": {"P": 0.02, "I": 0, "D": 0.05}, "yaw_rate": {"P": 0.05}},
    "sensors": "dgps",
    "wind": {"speed_mps": 1.5, "from_deg": 315, "gust": {"model": "dryden", "sigma_mps": 0.3}},
    "initial": {"down_m": -5, "yaw_deg": 90, "thrust1_n": 1.8, "servo4_deg": -10},
    "phases": [
        {"at_s": 0, "mode": "idle"},
        {"at_s": 5, "mode": "closed_loop", "setpoints": {"height_m": 5, "yaw_rate_dps": 10}},
        {"at_s": 30, "mode": "frozen", "average_s": 20, "servo_deg": [0, 0, 0, 0]},
        {"at_s": 60, "mode": "waypoint", "guidance": "ghost", "u_d_mps": 1.0,
         "switch_radius_m": 3, "hlc": {"kp_chi": 0.1},
         "waypoints": [[-20, -20, -4], [20, -20, -4], [20, 20, -4], [-20, 20, -4]]},
        {"at_s": 100, "mode": "manual", "thrust_n": [1, 1, 1, 1], "servo_deg": [90, -90, 0, 45.5]},
    ],
}


def test_spec_example_loads_with_its_values():
    scenario = load_scenario(SPEC_EXAMPLE)
    assert scenario.duration_s == 70 and scenario.seed == 1 and scenario.dt_s == 0.02
    assert scenario.params == {"k_omega": 4.42}
    assert scenario.wind.gust is None
    assert scenario.initial.given() == {"north_m": 0, "east_m": 0, "down_m": -0.5, "yaw_deg": 0}
    first, second = scenario.phases
    assert isinstance(first, ClosedLoopPhase) and first.setpoints.height_m == 12
    assert first.setpoints.yaw_rate_dps is None
    assert isinstance(second, ManualPhase) and second.thrust_n == [0, 0, 0, 0]


def test_every_key_loads_and_defaults_apply():
    scenario = parse_scenario(FULL)
    assert scenario.gains["roll"].D == 0.05 and scenario.gains["yaw_rate"].I is None
    waypoint = scenario.phases[3]
    assert isinstance(waypoint, WaypointPhase)
    assert waypoint.guidance == "ghost" and waypoint.waypoints[2] == [20, 20, -4]
    minimal = load_scenario('{"duration_s": 1, "phases": [{"at_s": 0, "mode": "idle"}]}')
    assert (minimal.preset, minimal.sensors, minimal.seed, minimal.dt_s) == ("mk2", "ideal", 0, 0.02)
    assert minimal.wind.speed_mps == 0 and minimal.initial.given() == {}
    wp = load_scenario('{"duration_s": 9, "phases": [{"at_s": 0, "mode": "waypoint",'
                       ' "waypoints": [[0, 0, -1], [5, 0, -1]]}]}').phases[0]
    assert wp.guidance == "dynamic" and wp.u_d_mps is None and wp.hlc == {}


def test_phase_at_follows_the_timeline():
    scenario = parse_scenario(FULL)
    modes = [scenario.phase_at(t).mode for t in (0, 4.99, 5, 29.9, 30, 60, 99.99, 100, 119)]
    assert modes == ["idle", "idle", "closed_loop", "closed_loop", "frozen", "waypoint",
                     "waypoint", "manual", "manual"]
    assert scenario.phase_index_at(75) == 3


def _with(path: str, value):
    """FULL with the value at dotted `path` replaced (`...` deletes it)."""
    doc = copy.deepcopy(FULL)
    *parents, last = [int(p) if p.isdigit() else p for p in path.split(".")]
    node = doc
    for key in parents:
        node = node[key]
    if value is ...:
        del node[last]
    else:
        node[last] = value
    return doc


BAD = [
    # unknown keys
    (_with("colour", "red"), "colour: unknown key"),
    (_with("wind.gusts", None), "wind.gusts: unknown key"),
    (_with("phases.1.setpoints.altitude_m", 3), "phases[1].setpoints.altitude_m: unknown key"),
    (_with("phases.0.thrust_n", [0, 0, 0, 0]), "phases[0].thrust_n: unknown key"),
    (_with("initial.x_m", 1), "initial.x_m: unknown key"),
    # wrong types, no coercion
    (_with("duration_s", "120"), "duration_s: must be a number, got string '120'"),
    (_with("duration_s", True), "duration_s: must be a number, got true"),
    (_with("seed", 1.0), "seed: must be an integer, got 1.0"),
    (_with("wind.speed_mps", None), "wind.speed_mps: must be a number, got null"),
    (_with("phases", {}), "phases: must be a list"),
    (_with("phases.4.thrust_n", "1,1,1,1"), "phases[4].thrust_n: must be a list"),
    (_with("phases.2", 5), "phases[2]: must be an object"),
    (_with("name", 5), "name: must be a string"),
    (_with("phases.3.waypoints.1", [20, "-20", -4]), "phases[3].waypoints[1][1]: must be a number"),
    # NaN / infinite
    (_with("wind.speed_mps", float("nan")), "wind.speed_mps: must be a finite number, got NaN"),
    (_with("phases.4.servo_deg.2", float("inf")), "phases[4].servo_deg[2]: must be a finite number"),
    (_with("initial.yaw_deg", float("-inf")), "initial.yaw_deg: must be a finite number, got -Inf"),
    (_with("phases.3.hlc.kp_chi", float("nan")), "phases[3].hlc.kp_chi: must be a finite number"),
    (_with("params.k_omega", float("nan")), "params.k_omega: must be a finite number or a list"),
    (_with("params.J", [1.0, float("nan"), 2.0]),
     "params.J: must be a finite number or a list of them, got NaN"),
    (_with("params.J", []), "params.J: must be a finite number or a list of them, got a list of 0"),
    # durations, periods, timeline
    (_with("duration_s", -5), "duration_s: must be > 0, got -5"),
    (_with("duration_s", 0), "duration_s: must be > 0, got 0"),
    (_with("duration_s", 1e9), "duration_s: must be <= 86400"),
    (_with("duration_s", ...), "duration_s: is required"),
    (_with("dt_s", 0), "dt_s: must be > 0, got 0"),
    (_with("dt_s", 0.2), "dt_s: must be <= 0.1, got 0.2"),
    (_with("phases", []), "phases: must have at least 1 item(s), got 0"),
    (_with("phases", ...), "phases: is required"),
    (_with("phases.0.at_s", 1), "phases[0].at_s: the first phase must start at 0, got 1"),
    (_with("phases.2.at_s", 5), "phases[2].at_s: must be greater than phases[1].at_s (5), got 5"),
    (_with("phases.2.at_s", 4), "phases[2].at_s: must be greater than phases[1].at_s (5), got 4"),
    (_with("phases.4.at_s", 120), "phases[4].at_s: must be less than duration_s (120), got 120"),
    (_with("phases.1.at_s", -1), "phases[1].at_s: must be >= 0, got -1"),
    (_with("phases.1.at_s", ...), "phases[1].at_s: is required"),
    # modes
    (_with("phases.1.mode", "hover"), "phases[1].mode: must be one of 'idle', 'manual', "),
    (_with("phases.1.mode", ...), "phases[1].mode: is required"),
    (_with("phases.4.thrust_n", [1, 1, 1]), "phases[4].thrust_n: expected 4 values, got 3"),
    (_with("phases.4.servo_deg", [0] * 5), "phases[4].servo_deg: expected 4 values, got 5"),
    (_with("phases.4.thrust_n", ...), "phases[4].thrust_n: is required"),
    (_with("phases.4.thrust_n.0", -0.1), "phases[4].thrust_n[0]: must be >= 0, got -0.1"),
    (_with("phases.4.servo_deg.3", 90.5), "phases[4].servo_deg[3]: must be <= 90, got 90.5"),
    (_with("phases.4.servo_deg.0", -91), "phases[4].servo_deg[0]: must be >= -90, got -91"),
    (_with("phases.1.setpoints.yaw_deg", 0), "phases[1].setpoints: give yaw_deg or yaw_rate_dps"),
    (_with("phases.1.setpoints.height_m", -1), "phases[1].setpoints.height_m: must be >= 0"),
    (_with("phases.1.setpoints.roll_deg", 120), "phases[1].setpoints.roll_deg: must be <= 90"),
    (_with("phases.2.average_s", 0), "phases[2].average_s: must be > 0, got 0"),
    (_with("phases.2.average_s", ...), "phases[2].average_s: is required"),
    (_with("phases.2.servo_deg", [0, 0]), "phases[2].servo_deg: expected 4 values, got 2"),
    (_with("phases.3.waypoints", [[0, 0, -1]]), "phases[3].waypoints: expected at least 2 waypoints"),
    (_with("phases.3.waypoints", [[0, 0, -1]] * 1001), "phases[3].waypoints: 1001 waypoints, at most"),
    (_with("phases.3.waypoints.0", [0, 0]), "phases[3].waypoints[0]: expected 3 values, got 2"),
    (_with("phases.3.waypoints.0", [0, 0, 2]), "phases[3].waypoints[0]: D must be <= 0"),
    (_with("phases.3.guidance", "pure_pursuit"), "phases[3].guidance: must be one of 'dynamic' or "),
    (_with("phases.3.u_d_mps", 0), "phases[3].u_d_mps: must be > 0, got 0"),
    (_with("phases.3.switch_radius_m", -3), "phases[3].switch_radius_m: must be > 0, got -3"),
    (_with("phases.3.hlc", {"kp_chi": "big"}), "phases[3].hlc.kp_chi: must be a number"),
    # preset, params, gains
    (_with("preset", "mk3"), "preset: must be one of 'mk2', 'flight-2012-04-12' or "),
    (_with("params.k_omegaa", 1.0), "params.k_omegaa: unknown parameter"),
    (_with("params.J", [1.0, 2.0]), "params.J: expected shape (3, 3), got (2,)"),
    (_with("params.k_omega", "4.42"), "params.k_omega: must be a finite number or a list of "
     "them, got string '4.42'"),
    (_with("params.k_omega", True), "params.k_omega: must be a finite number or a list"),
    (_with("gains.rol", {"P": 1}), "gains.rol: must be one of 'roll', 'pitch', 'yaw', "),
    (_with("gains.roll.Q", 1), "gains.roll.Q: unknown key"),
    (_with("gains.roll.P", -0.1), "gains.roll.P: must be >= 0, got -0.1"),
    (_with("gains.roll.P", "0.1"), "gains.roll.P: must be a number, got string '0.1'"),
    # sensors, wind, initial
    (_with("sensors", "rtk"), "sensors: must be one of 'ideal', 'sgps' or 'dgps', got string"),
    (_with("wind.speed_mps", -1), "wind.speed_mps: must be >= 0, got -1"),
    (_with("wind.gust", {"model": "von_karman", "sigma_mps": 1}), "wind.gust.model: must be one"),
    (_with("wind.gust", {"model": "dryden", "sigma_mps": -1}), "wind.gust.sigma_mps: must be >= 0"),
    (_with("wind.gust", {"model": "dryden"}), "wind.gust.sigma_mps: is required"),
    (_with("initial.height_m", 2), "initial: give height_m or down_m, not both"),
    (_with("initial.down_m", 3), "initial.down_m: must be <= 0, got 3"),
    (_with("initial.servo4_deg", 100), "initial.servo4_deg: must be <= 90, got 100"),
    (_with("initial.thrust1_n", -1), "initial.thrust1_n: must be >= 0, got -1"),
]


@pytest.mark.parametrize("doc, message", BAD, ids=[m.split(":")[0] + f"#{i}"
                                                     for i, (_, m) in enumerate(BAD)])
def test_bad_document_is_rejected_naming_the_key(doc, message):
    text = json.dumps(doc)  # NaN/Infinity become the JSON literals Python's json writes
    with pytest.raises(ScenarioError) as info:
        load_scenario(text)
    assert str(info.value).startswith(message)
    assert "\n" not in str(info.value)


def test_every_bad_document_differs_from_a_good_one():
    """The table above cannot pass vacuously: FULL itself is accepted."""
    assert parse_scenario(FULL).phases[4].servo_deg == [90, -90, 0, 45.5]


@pytest.mark.parametrize("text, message", [
    ('{"duration_s": 1,\n  "phases": [\n    {"at_s": 0 "mode": "idle"}]}',
     "line 3 column 16: Expecting ',' delimiter"),
    ("", "line 1 column 1: Expecting value"),
    ('{"duration_s": 1, "duration_s": 2, "phases": []}', "duplicate key 'duration_s'"),
    ("[1, 2]", "(document): must be an object, got a list of 2"),
    ('{"duration_s": Infinity, "phases": [{"at_s": 0, "mode": "idle"}]}',
     "duration_s: must be a finite number, got Infinity"),
    ('{"duration_s": 1e400, "phases": [{"at_s": 0, "mode": "idle"}]}',
     "duration_s: must be a finite number, got Infinity"),
    (b'{"duration_s": \xff}', "not UTF-8 text"),
])
def test_unparsable_text_is_rejected_with_its_position(text, message):
    with pytest.raises(ScenarioError) as info:
        load_scenario(text)
    assert str(info.value).startswith(message)


def test_scenario_error_is_a_value_error():
    assert issubclass(ScenarioError, ValueError)
