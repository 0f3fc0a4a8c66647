"""The gusts keep their time scale whatever the controller tick: a tick that is not a multiple
of the 10 ms physics step takes shorter physics steps, and the gust filter counts those."""

from __future__ import annotations

import numpy as np

from flight.flight import Flight


def _wind_every_100_ms(dt: float, seconds: float = 20.0) -> np.ndarray:
    flight = Flight(wind_speed_mps=1.0, gust_sigma_mps=0.3, seed=5, dt=dt)
    rows = [flight.step() for _ in range(round(seconds / dt))]
    per = round(0.1 / dt)
    return np.array([[r["wind_n_mps"], r["wind_e_mps"]] for r in rows[::per]])


def test_a_25_ms_tick_sees_the_gusts_of_a_20_ms_tick():
    a, b = _wind_every_100_ms(0.02), _wind_every_100_ms(0.025)
    assert np.std(a[:, 1]) > 0.05  # gusty
    np.testing.assert_allclose(b, a, atol=1e-12)
