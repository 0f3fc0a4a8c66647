"""Hand trim: thruster commands that hold the airship level in a still hover."""

from __future__ import annotations

import numpy as np

from sim.params import Params


def hover_trim(params: Params) -> np.ndarray:
    """Commands (thrust 1..4 in N, servos 0) for a level hover, from the force balance and the
    moment balance about the CB of eq 4.3-4.4: sum T_i = h_a g and sum r_x,i T_i = m g x_cg,
    with equal front (1, 4) and equal rear (2, 3) thrusts."""
    pos = params.positions
    total = params.heaviness * params.g
    moment = params.mass * params.g * params.r_cg[0]
    x_front, x_rear = pos[0, 0], pos[1, 0]
    front = (moment / 2 - x_rear * total / 2) / (x_front - x_rear)
    rear = total / 2 - front
    return np.array([front, rear, rear, front, 0.0, 0.0, 0.0, 0.0])


def thrust_fields(cmd: np.ndarray) -> dict[str, float]:
    """The scenario `initial` fields that start the thrusters at the commanded thrusts."""
    return {f"thrust{i + 1}_n": float(cmd[i]) for i in range(4)}
