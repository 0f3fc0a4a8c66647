"""Open-loop flights of a logged flight's segments under many parameter sets, in one compiled call:
the model that `flight.identify` fits flies the log's own thrust and servo commands.

`fly_segments` flies S segments (each started from a state at its first tick: the log's, or an
estimate of it) under P parameter sets: S airships per set, P x S in all, each set's columns
with its own initial states and its own `Model`
(the sets' scalars, apparent-mass inverses, J_a and thruster positions stacked in a
`ModelStack`). Every tick holds the logged command over its 20 ms (as the flight software held
it) and moves the wind linearly from the logged wind at the tick to the logged wind at the next
one; the plant is `sim.dynamics.advance`, the one every flight of the project flies.
"""

from __future__ import annotations

from typing import NamedTuple, Sequence

import numpy as np

from accel.jit import njit
from sim.dynamics import N_ACT, N_STATE, RK4, WORK_ROWS, Model, PlantState, advance
from sim.plant import measure_columns
from sim.wind import WindBlock

# The channels `fly_segments` records per tick, as the flight-log columns name them (SI, angles in
# degrees as the log has them).
CHANNELS = ("u_mps", "v_mps", "w_mps", "p_dps", "q_dps", "r_dps", "roll_deg", "pitch_deg", "yaw_deg",
            "height_m")
N_CHANNELS = len(CHANNELS)


class ModelStack(NamedTuple):
    """P parameter sets packed for the integrator, one `sim.dynamics.Model` per row."""

    scalars: np.ndarray  # P x N_P
    inv_mass: np.ndarray  # P x 6 x 6
    j_a: np.ndarray  # P x 9
    positions: np.ndarray  # P x 4 x 3


def stack_models(models: Sequence[Model]) -> ModelStack:
    """The models as one `ModelStack` (C-contiguous, so each row is the arrays `advance` takes)."""
    return ModelStack(*(np.ascontiguousarray(np.stack([m[f] for m in models])) for f in range(4)))


@njit(cache=True, nogil=True)
def fly_segments(x0, act0, cmds, winds, starts, n_ticks, dt, sub, models, out):
    """Fly every segment under every parameter set, open loop, and record its channels.

    x0 (P x 13 x S), act0 (8 x S): each segment's state (per set) and actuators at its first tick; cmds
    (ticks x 8: thrust N, servo rad) and winds (ticks x 3, NED m/s): the log's commands and wind
    per tick; starts (S, int64): each segment's first tick; n_ticks ticks of dt, each `sub` RK4
    steps; models: a `ModelStack` of P sets. out (P x S x n_ticks x N_CHANNELS) receives the
    CHANNELS of segment s under set j after each of its ticks (out[j, s, k]: at tick
    starts[s] + k + 1)."""
    n_sets, n_seg = models.scalars.shape[0], x0.shape[2]
    rad_to_deg = 180.0 / np.pi
    for j in range(n_sets):
        model = Model(models.scalars[j], models.inv_mass[j], models.j_a[j], models.positions[j])
        plant = PlantState(x0[j].copy(), act0.copy(), np.zeros((6, 0)))
        work = np.zeros((WORK_ROWS, n_seg))
        cmd = np.empty((N_ACT, n_seg))
        mean = np.zeros((3, n_seg))
        gusts = np.empty((2, 3, n_seg))  # the wind at the tick and at the next: linear between
        meas = np.empty((12, n_seg))
        for k in range(n_ticks):
            for s in range(n_seg):
                i = starts[s] + k
                for c in range(N_ACT):
                    cmd[c, s] = cmds[i, c]
                for c in range(3):
                    gusts[0, c, s] = winds[i, c]
                    gusts[1, c, s] = winds[i + 1, c]
            advance(plant, cmd, dt / sub, sub, RK4, WindBlock(mean, gusts, 0, sub), model, work)
            x = plant.x
            measure_columns(x, meas)
            for s in range(n_seg):
                out[j, s, k, 0], out[j, s, k, 1], out[j, s, k, 2] = x[7, s], x[8, s], x[9, s]
                out[j, s, k, 3] = x[10, s] * rad_to_deg
                out[j, s, k, 4] = x[11, s] * rad_to_deg
                out[j, s, k, 5] = x[12, s] * rad_to_deg
                out[j, s, k, 6] = meas[6, s] * rad_to_deg
                out[j, s, k, 7] = meas[7, s] * rad_to_deg
                out[j, s, k, 8] = meas[8, s] * rad_to_deg
                out[j, s, k, 9] = -x[2, s]


# The initial-state channels of a segment, as the log names them (`initial_states`).
STATE_CHANNELS = ("height_m", "roll_deg", "pitch_deg", "yaw_deg", "u_mps", "v_mps", "w_mps", "p_dps", "q_dps",
                  "r_dps")


def initial_states(values: np.ndarray, north: np.ndarray, east: np.ndarray) -> np.ndarray:
    """The integrator's states (13 x S) of segments whose STATE_CHANNELS are `values` (S x 10, the
    log's units) at `north`, `east` (S): the attitude quaternion of eq 2.1's Z-Y-X angles, as
    sim.frames.euler_to_quaternion makes it, for every segment at once."""
    half = 0.5 * np.radians(values[:, 1:4])
    cr, cp, cy = np.cos(half).T
    sr, sp, sy = np.sin(half).T
    x = np.empty((N_STATE, len(values)))
    x[0], x[1], x[2] = north, east, -values[:, 0]
    x[3] = cr * cp * cy + sr * sp * sy
    x[4] = sr * cp * cy - cr * sp * sy
    x[5] = cr * sp * cy + sr * cp * sy
    x[6] = cr * cp * sy - sr * sp * cy
    x[7:10] = values[:, 4:7].T
    x[10:13] = np.radians(values[:, 7:10]).T
    return x


def segment_states(columns: dict[str, np.ndarray], starts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The integrator's state (13 x S) and actuators (8 x S) at each segment's first tick, from the
    log's position, attitude, body velocity, rates and actuator states."""
    values = np.stack([np.asarray(columns[c], dtype=float)[starts] for c in STATE_CHANNELS], axis=1)
    x = initial_states(values, np.asarray(columns["north_m"])[starts], np.asarray(columns["east_m"])[starts])
    act = np.stack([np.asarray(columns[f"thrust{t}_n"], dtype=float)[starts] for t in range(1, 5)]
                   + [np.radians(np.asarray(columns[f"servo{t}_deg"], dtype=float)[starts]) for t in range(1, 5)])
    return x, np.ascontiguousarray(act)
