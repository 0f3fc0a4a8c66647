"""The compiled closed-loop path of the headless runner logs what the tick-by-tick path logs."""

import numpy as np
import pytest

from flight.scenario_run import flight_for, run
from flight.modes import apply_phase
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


def tick_by_tick(scenario):
    flight = flight_for(scenario)
    bounds = [round(p.at_s / scenario.dt_s) for p in scenario.phases]
    rows = []
    for k in range(round(scenario.duration_s / scenario.dt_s) + 1):
        if k in bounds:
            apply_phase(flight.controller, scenario.phases[bounds.index(k)], flight.t)
        row = flight.step()
        rows.append([np.nan if row[c] is None else row[c] for c in NUMERIC_COLUMNS])
    return np.array(rows)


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
