"""A Monte Carlo run is the same flight however many runs fly: run i's drawn wind, gusts and
sensor noise are its own (so a study can be extended, or one run flown again)."""

from __future__ import annotations

import numpy as np

from flight.montecarlo import METRICS, WindDraws, fly_montecarlo
from telemetry.scenario import parse_scenario

SHORT = {"name": "short gusty leg", "duration_s": 40, "seed": 3, "sensors": "sgps",
         "phases": [{"at_s": 0, "mode": "closed_loop", "setpoints": {"height_m": 3}},
                    {"at_s": 5, "mode": "waypoint", "waypoints": [[0, 0, -3], [0, 15, -3]]}]}
RANGES = ((0.0, 1.0), (0.0, 360.0), (0.1, 0.3))


def test_run_i_draws_and_flies_the_same_with_more_runs_and_a_longer_scenario():
    few, more = WindDraws.uniform(2, 11, *RANGES), WindDraws.uniform(5, 11, *RANGES)
    for name in ("speed_mps", "from_deg", "gust_sigma_mps"):
        assert np.array_equal(getattr(few, name), getattr(more, name)[:2])
    a = fly_montecarlo(parse_scenario(SHORT), few)
    assert np.all(a[:, 0] == 1)  # completed, well before the end
    assert np.array_equal(a, fly_montecarlo(parse_scenario(SHORT), more)[:2], equal_nan=True)
    longer = fly_montecarlo(parse_scenario({**SHORT, "duration_s": 47}), few)
    flown = [i for i, name in enumerate(METRICS) if name != "energy_ns"]  # energy: to the end
    assert np.array_equal(a[:, flown], longer[:, flown], equal_nan=True)
