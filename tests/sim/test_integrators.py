"""The plant's two integrators: RK4 (every flight) and the explicit midpoint method (Monte Carlo)
converge at their orders, and the batch API takes only those two."""

import numpy as np
import pytest

from sim.dynamics import MIDPOINT, RK4, WORK_ROWS, PlantState, advance, build_model
from sim.params import load_params
from sim.plant import AirshipBatch, initial_state
from sim.wind import Wind

P = load_params()
TUMBLING = {"height_m": 10.0, "u_mps": 0.8, "v_mps": -0.2, "p_dps": 10.0, "q_dps": 15.0, "r_dps": 30.0}


def coast(order: int, h: float, seconds: float = 2.0) -> np.ndarray:
    """The state after `seconds` of a tumbling, sinking airship with its thrusters off, in still
    air, stepped at h."""
    m = build_model(P)
    x, act = initial_state(TUMBLING, P)
    X, A, n = x[:, None].copy(), act[:, None].copy(), round(seconds / h)
    advance(PlantState(X, A, np.zeros((6, 0))), np.zeros((8, 1)), h, n, order, Wind(step_s=h).block(n), m,
            np.zeros((WORK_ROWS, 1)))
    return X[:, 0]


@pytest.mark.parametrize("order, low, high", [(MIDPOINT, 3.0, 5.5), (RK4, 10.0, 24.0)])
def test_halving_the_step_divides_the_error_by_two_to_the_order(order, low, high):
    reference = coast(RK4, 0.0025)
    coarse, fine = (np.abs(coast(order, h) - reference).max() for h in (0.08, 0.04))
    assert low < coarse / fine < high


def test_the_batch_takes_rk4_or_the_midpoint_method_only():
    with pytest.raises(ValueError, match="order"):
        AirshipBatch(P, Wind(n=2, step_s=0.02), order=3)
