"""The compiled closed-loop path of the headless runner logs what the tick-by-tick path logs."""

import numpy as np
import pytest

from flight.scenario_run import run
from telemetry.columns import NUMERIC_COLUMNS
from telemetry.scenario import parse_scenario

SCENARIO = parse_scenario({
    "duration_s": 40, "seed": 5,
    "wind": {"speed_mps": 0.6, "from_deg": 30, "gust": {"model": "dryden", "sigma_mps": 0.2}},
    "initial": {"height_m": 0.0},
    "phases": [
        {"at_s": 0, "mode": "closed_loop", "setpoints": {"roll_deg": 0, "pitch_deg": 0, "yaw_deg": 0,
                                                         "u_mps": 0, "height_m": 4}},
        {"at_s": 10, "mode": "waypoint", "waypoints": [[0, 0, -4], [0, 20, -5], [20, 20, -4]]},
        {"at_s": 35, "mode": "closed_loop", "setpoints": {"yaw_rate_dps": 20}},
    ],
})


EVERY_MODE = parse_scenario({
    "duration_s": 60, "seed": 3,
    "wind": {"speed_mps": 0.5, "from_deg": 200, "gust": {"model": "dryden", "sigma_mps": 0.2}},
    "initial": {"height_m": 0.0},
    "phases": [
        {"at_s": 0, "mode": "idle"},
        {"at_s": 2, "mode": "manual", "thrust_n": [2.2, 2.2, 2.2, 2.2], "servo_deg": [10, 10, 10, 10]},
        {"at_s": 8, "mode": "closed_loop", "setpoints": {"roll_deg": 0, "pitch_deg": 0, "yaw_deg": 30,
                                                         "u_mps": 0.3, "height_m": 3}},
        {"at_s": 20, "mode": "frozen", "average_s": 4},
        {"at_s": 26, "mode": "waypoint", "waypoints": [[0, 0, -3], [15, 5, -4], [20, 20, -3]]},
        {"at_s": 50, "mode": "frozen", "average_s": 2, "servo_deg": [0, 0, 0, 0]},
        {"at_s": 55, "mode": "closed_loop", "setpoints": {"yaw_rate_dps": 15}},
    ],
})


def tick_by_tick(scenario):
    return run(scenario, compiled=False)[0]


@pytest.mark.parametrize("sensors", ["ideal", "dgps"])
def test_every_mode_flies_compiled_and_logs_what_the_tick_by_tick_path_logs(sensors):
    """idle, manual, closed_loop, frozen (after a closed-loop phase, averaging its commands, and
    with a servo override) and waypoint: the compiled log is the tick-by-tick one bit for bit."""
    scenario = EVERY_MODE.model_copy(update={"sensors": sensors})
    (compiled, modes, _), reference = run(scenario), tick_by_tick(scenario)
    assert compiled.shape == reference.shape == (3001, len(NUMERIC_COLUMNS))
    assert np.array_equal(compiled, reference, equal_nan=True)
    assert [modes[k] for k in (0, 200, 500, 1100, 1400, 2600, 2900)] == [
        "idle", "manual", "closed_loop", "frozen", "waypoint", "frozen", "closed_loop"]
    # the phases really flew: airborne, the frozen thrusts are the closed loop's average (not 0),
    # the servo override holds, the setpoints are blank outside the closed-loop modes
    col = {c: NUMERIC_COLUMNS.index(c) for c in ("height_m", "thrust1_cmd_n", "servo1_cmd_deg", "height_d_m")}
    assert compiled[1000, col["height_m"]] > 2.0
    assert 0.5 < compiled[1100, col["thrust1_cmd_n"]] < 3.0
    assert compiled[2600, col["servo1_cmd_deg"]] == 0.0
    assert np.isnan(compiled[1100, col["height_d_m"]]) and compiled[500, col["height_d_m"]] == 3.0


@pytest.mark.parametrize("sensors", ["ideal", "sgps", "dgps"])
def test_compiled_and_tick_by_tick_logs_agree(sensors):
    scenario = SCENARIO.model_copy(update={"sensors": sensors})
    compiled, modes, _ = run(scenario)
    reference = tick_by_tick(scenario)
    assert compiled.shape == reference.shape
    assert np.array_equal(np.isnan(compiled), np.isnan(reference))
    assert np.nanmax(np.abs(compiled - reference)) < 1e-6
    assert modes[0] == "closed_loop" and modes[1000] == "waypoint" and modes[-1] == "closed_loop"
    # the waypoint phase really flew: the cross-track columns are filled there only
    x = NUMERIC_COLUMNS.index("xtrack_m")
    assert not np.isnan(compiled[600:1700, x]).any() and np.isnan(compiled[:500, x]).all()


def test_the_controllers_fly_on_what_the_sensors_measure():
    """With the outdoor sensors the compiled path flies on what they measure: the track wanders
    with the GPS's metre-level error, the height holds to the sonar's centimetres (it is under
    6 m), and the GPS's satellites are logged."""
    ideal, _, _ = run(SCENARIO)
    noisy, _, _ = run(SCENARIO.model_copy(update={"sensors": "sgps"}))
    k = slice(0, round(35 / SCENARIO.dt_s))  # to the end of the waypoint phase
    gap = {c: np.max(np.abs(noisy[k, NUMERIC_COLUMNS.index(c)] - ideal[k, NUMERIC_COLUMNS.index(c)]))
           for c in ("north_m", "east_m", "height_m")}
    assert 0.3 < max(gap["north_m"], gap["east_m"]) < 3.0 and gap["height_m"] < 0.5
    sats = NUMERIC_COLUMNS.index("gps_sats")
    assert np.all(noisy[:, sats] == 8) and np.isnan(ideal[:, sats]).all()
