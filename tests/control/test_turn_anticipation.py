"""Turn anticipation (GuidanceConfig.turn_anticipation, issue 22 sec 2): 0 flies the law as
printed bit for bit; 1 cuts u_d at the turns and meets the issue's figures on the Table 3-2
mission (no wind: largest distance from the path at the turns under 2 m, mission at most 15 %
longer; 0.83 m/s north wind: waylines 1 and 3 no worse than the printed law); the scenario
`hlc` takes it and refuses a value outside [0, 1] by its key."""

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest
from control_testkit import DT, meas

from control.guidance import GuidanceConfig, checked_waypoints, guidance_initial_state, guidance_step
from control.guidance_laws import SPEED_CUT_MAX, SPEED_CUT_RATE, speed_cut
from control.layout import G_TURN_ANTICIPATION, GCFG_SIZE, S_U, SETP_SIZE
from flight.scenario_run import run
from telemetry.scenario import ScenarioError, parse_scenario
from validation.cases import (
    TABLE_3_2,
    distance_from_path,
    fly,
    mission_end_time,
    mission_scenario,
    turn_overshoots,
    wayline_active,
)

ROOT = Path(__file__).resolve().parents[2]
NORTH_WIND = json.loads((ROOT / "scenarios" / "table-3-2-north-wind.json").read_text())
WAYPOINT_PHASE_S = 10.0  # both documents climb for 10 s, then fly Table 3-2


def with_turn_anticipation(document: dict, value: float, duration_s: float | None = None) -> dict:
    out = copy.deepcopy(document)
    out["phases"][1]["hlc"] = {**out["phases"][1].get("hlc", {}), "turn_anticipation": value}
    if duration_s is not None:
        out["duration_s"] = duration_s
    return out


# ----- the setting ------------------------------------------------------------------------

def test_the_setting_is_validated_and_packed_in_its_own_slot():
    assert GuidanceConfig().turn_anticipation == 0.0
    cfg = GuidanceConfig().updated({"turn_anticipation": 0.25})
    arr = cfg.to_array()
    assert arr.shape == (GCFG_SIZE,) and arr[G_TURN_ANTICIPATION] == 0.25
    assert np.array_equal(np.delete(arr, G_TURN_ANTICIPATION),
                          np.delete(GuidanceConfig().to_array(), G_TURN_ANTICIPATION))
    for bad in (-0.01, 1.01, 5):
        with pytest.raises(ValueError, match="turn_anticipation"):
            GuidanceConfig().updated({"turn_anticipation": bad})
    with pytest.raises(ValueError, match="turn_anticipation"):
        GuidanceConfig().updated({"turn_anticipation": "1"})


@pytest.mark.parametrize(("value", "problem"), [
    (1.5, "must be <= 1, got 1.5"), (-0.1, "must be >= 0, got -0.1"),
    (True, "must be a number, got true"), ("1", "must be a number, got string '1'")])
def test_a_scenario_refuses_a_value_outside_0_1_by_its_key(value, problem):
    with pytest.raises(ScenarioError) as err:
        parse_scenario(with_turn_anticipation(NORTH_WIND, value))
    assert str(err.value) == f"phases[1].hlc.turn_anticipation: {problem}"


def test_a_scenario_takes_it_into_the_guidance_it_flies():
    scenario = parse_scenario(with_turn_anticipation(NORTH_WIND, 0.5))
    assert GuidanceConfig().updated(scenario.phases[1].guidance_update()).turn_anticipation == 0.5
    for value in (0, 1):  # the ends of the range, as integers too
        parse_scenario(with_turn_anticipation(NORTH_WIND, value))


# ----- the kernel ------------------------------------------------------------------------------

NORTH_LINE = checked_waypoints([[0, 0, -4], [40, 0, -4]])


def speeds(value: float, m: np.ndarray, ticks: int, gstate=None) -> tuple[list[float], np.ndarray]:
    cfg = GuidanceConfig(turn_anticipation=value).to_array()
    gstate = guidance_initial_state() if gstate is None else gstate
    out, u = np.zeros(SETP_SIZE), []
    for _ in range(ticks):
        guidance_step(cfg, gstate, NORTH_LINE, m, DT, out)
        u.append(out[S_U])
    return u, gstate


def test_the_cut_follows_the_course_error_grows_at_its_rate_and_is_released_at_once():
    assert speed_cut(1.0) == 0.0 and speed_cut(0.0) == SPEED_CUT_MAX  # along the line; at 90 deg
    assert speed_cut(math.cos(math.radians(30))) == pytest.approx(1.6 * math.sin(math.radians(15)) ** 2)
    across = meas(north=5.0, east=-3.0, ve=1.0, yaw=math.pi / 2)  # course 90 deg to the wayline
    ticks = int(round(SPEED_CUT_MAX / SPEED_CUT_RATE / DT)) + 10
    u, gstate = speeds(1.0, across, ticks)
    assert u[0] == pytest.approx(1.0 - SPEED_CUT_RATE * DT)
    assert all(b < a for a, b in zip(u, u[1:ticks - 11]))  # growing at the rate
    assert u[-1] == pytest.approx(1.0 - SPEED_CUT_MAX)
    along, _ = speeds(1.0, meas(north=5.0, vn=1.0), 1, gstate)
    assert along == [1.0]  # course back on the line: u_d at once
    half, _ = speeds(0.5, across, ticks)
    assert half[-1] == pytest.approx(1.0 - 0.5 * SPEED_CUT_MAX)  # in between it scales the cut
    slow, _ = speeds(1.0, meas(north=5.0, ve=0.05), 50)  # below the minimum ground speed: no cut
    assert slow == [1.0] * 50


def test_zero_leaves_u_d_exactly_as_printed():
    for m in (meas(north=5.0, east=-3.0, ve=1.0, yaw=math.pi / 2), meas(north=5.0, vn=-0.7, ve=0.3)):
        u, _ = speeds(0.0, m, 300)
        assert u == [1.0] * 300


# ----- flights ---------------------------------------------------------------------------------

@pytest.mark.parametrize("document", [mission_scenario("dynamic", 0.0), mission_scenario("ghost", 0.0),
                                      NORTH_WIND], ids=["V7-dynamic", "V7-ghost", "north-wind"])
def test_zero_flies_the_same_log_as_without_the_key_bit_for_bit(document):
    plain, modes, _ = run(parse_scenario(document))
    zero, zero_modes, _ = run(parse_scenario(with_turn_anticipation(document, 0.0)))
    assert modes == zero_modes
    assert np.array_equal(plain, zero, equal_nan=True)


def mission_time(log) -> float:
    return mission_end_time(log) - WAYPOINT_PHASE_S


def on_waylines(log, targets=(1, 3)) -> dict[int, tuple[float, float]]:
    """Mean and largest distance from the drawn path while flying the waylines to `targets`."""
    distance = distance_from_path(log["north_m"], log["east_m"], TABLE_3_2)
    return {k: (float(distance[wayline_active(log, k)].mean()), float(distance[wayline_active(log, k)].max()))
            for k in targets}


def test_full_anticipation_turns_within_2_m_without_wind_at_most_15_percent_slower():
    """As V7 measures it: the largest distance from the path over the first 20 m after each turn.
    The printed law: 2.45, 3.48, 3.94 m, mission 154.3 s; anticipated: 1.61, 1.56, 1.68 m, 167.8 s."""
    document = mission_scenario("dynamic", 0.0)
    document["duration_s"] = 200.0  # room for the slower mission (V7 flies 180 s)
    printed, anticipated = fly(document), fly(with_turn_anticipation(document, 1.0))
    turns_printed, turns = turn_overshoots(printed, TABLE_3_2), turn_overshoots(anticipated, TABLE_3_2)
    assert max(turns_printed) == pytest.approx(3.94, abs=0.01)
    assert max(turns) < 2.0
    assert turns == pytest.approx([1.61, 1.56, 1.68], abs=0.01)
    assert mission_time(printed) == pytest.approx(154.28, abs=0.05)
    assert mission_time(anticipated) <= 1.15 * mission_time(printed)
    assert mission_time(anticipated) == pytest.approx(167.84, abs=0.05)


def test_full_anticipation_is_no_worse_on_waylines_1_and_3_in_the_north_wind():
    """scenarios/table-3-2-north-wind.json (0.83 m/s from the north, sec 3.3.2.5 case 2): mean and
    largest distance from the path on the crosswind waylines 1 and 3, each no larger than the
    printed law's (printed 1.37/4.41 m and 0.38/0.81 m; anticipated 1.16/3.87 m and 0.28/0.79 m)."""
    printed = on_waylines(fly(NORTH_WIND))
    anticipated = on_waylines(fly(with_turn_anticipation(NORTH_WIND, 1.0)))
    for k in (1, 3):
        assert anticipated[k][0] <= printed[k][0] and anticipated[k][1] <= printed[k][1], (k, printed, anticipated)
    assert [*printed[1], *printed[3]] == pytest.approx([1.371, 4.415, 0.379, 0.808], abs=0.002)
    assert [*anticipated[1], *anticipated[3]] == pytest.approx([1.156, 3.865, 0.284, 0.793], abs=0.002)


def test_the_tick_by_tick_path_of_the_live_server_flies_it_as_the_compiled_one():
    document = with_turn_anticipation(NORTH_WIND, 1.0, duration_s=70.0)  # through the first turn
    scenario = parse_scenario(document)
    compiled, reference = run(scenario)[0], run(scenario, compiled=False)[0]
    assert np.array_equal(compiled, reference, equal_nan=True)
    assert not np.array_equal(compiled, run(parse_scenario({**document, "phases": NORTH_WIND["phases"]}))[0],
                              equal_nan=True)  # and it is not the printed law
