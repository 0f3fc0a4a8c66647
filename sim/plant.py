"""The plant as objects: one airship (`Airship`) or N independent ones (`AirshipBatch`).

Both step the same compiled integrator (sim.dynamics) with a physics step of at most 10 ms
under the 50 Hz controller tick, and report their state in flight-log field names.
"""

from __future__ import annotations

import math
import os
from typing import Mapping

import numpy as np

from accel.jit import FASTMATH, njit
from sim.dynamics import (
    MIDPOINT,
    N_ACT,
    N_STATE,
    RK4,
    WORK_ROWS,
    Model,
    PlantState,
    advance,
    advance_groups,
    build_model,
)
from sim.frames import body_to_ned_matrix, euler_to_quaternion, quaternion_to_euler
from sim.params import Params
from sim.wind import Wind

PHYSICS_STEP_S = 0.01
THRUSTERS = range(4)

INITIAL_FIELDS = (
    "north_m", "east_m", "down_m", "height_m", "roll_deg", "pitch_deg", "yaw_deg",
    "u_mps", "v_mps", "w_mps", "p_dps", "q_dps", "r_dps",
    *(f"thrust{i + 1}_n" for i in THRUSTERS), *(f"servo{i + 1}_deg" for i in THRUSTERS),
)


def initial_state(initial: Mapping[str, float] | None, params: Params
                  ) -> tuple[np.ndarray, np.ndarray]:
    """State and actuator vectors from flight-log fields (scenario `initial`); the rest 0.
    Thrusts and servo angles must be ones the airship's thrusters can give."""
    init = dict(initial or {})
    unknown = set(init) - set(INITIAL_FIELDS)
    if unknown:
        raise ValueError(f"initial.{sorted(unknown)[0]}: unknown state field")
    if "height_m" in init and "down_m" in init:
        raise ValueError("initial.height_m: give height_m or down_m, not both")
    x = np.zeros(N_STATE)
    x[0], x[1] = init.get("north_m", 0.0), init.get("east_m", 0.0)
    x[2] = init.get("down_m", -init.get("height_m", 0.0))
    x[3:7] = euler_to_quaternion(*(math.radians(init.get(k, 0.0)) for k in ("roll_deg", "pitch_deg", "yaw_deg")))
    x[7:10] = [init.get(k, 0.0) for k in ("u_mps", "v_mps", "w_mps")]
    x[10:13] = [math.radians(init.get(k, 0.0)) for k in ("p_dps", "q_dps", "r_dps")]
    act = np.zeros(N_ACT)
    act[:4] = [init.get(f"thrust{i + 1}_n", 0.0) for i in THRUSTERS]
    act[4:] = [math.radians(init.get(f"servo{i + 1}_deg", 0.0)) for i in THRUSTERS]
    for i in THRUSTERS:
        if not 0.0 <= act[i] <= params.thrust_max:
            raise ValueError(f"initial.thrust{i + 1}_n: {act[i]:g} is out of range "
                             f"[0, {params.thrust_max:g}] N (thrust_max)")
        if abs(act[4 + i]) > params.servo_max + 1e-12:
            raise ValueError(f"initial.servo{i + 1}_deg: {math.degrees(act[4 + i]):g} is out of "
                             f"range +-{math.degrees(params.servo_max):g} deg (servo_max)")
    return x, act


def substeps(dt: float, step_s: float = PHYSICS_STEP_S) -> int:
    """Number of physics steps (each at most step_s) in one controller tick dt."""
    return max(1, math.ceil(dt / step_s - 1e-9))


@njit(cache=True, fastmath=FASTMATH, inline="always", error_model="numpy")
def truth(n: float, e: float, d: float, q0: float, q1: float, q2: float, q3: float, u: float,
          v: float, w: float, p: float, q: float, r: float) -> tuple[float, ...]:
    """The controller's 12-vector (north, east, down, vn, ve, vd, roll, pitch, yaw, p, q, r) of
    the state's 13 values (position, attitude quaternion, body velocity and rates)."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = body_to_ned_matrix(q0, q1, q2, q3)
    roll, pitch, yaw = quaternion_to_euler(q0, q1, q2, q3)
    return (n, e, d, r00 * u + r01 * v + r02 * w, r10 * u + r11 * v + r12 * w,
            r20 * u + r21 * v + r22 * w, roll, pitch, yaw, p, q, r)


@njit(cache=True, error_model="numpy")
def measure_truth(x: np.ndarray, out: np.ndarray) -> None:
    """`truth` of one airship's state x into `out` (12)."""
    values = truth(x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8], x[9], x[10], x[11], x[12])
    for k in range(12):
        out[k] = values[k]


@njit(cache=True, error_model="numpy")
def measure_columns(x: np.ndarray, out: np.ndarray) -> None:
    """`truth` of every airship, one per column of x (13 x N), into the columns of `out`
    (12 x N): a loop LLVM runs on SIMD lanes."""
    for i in range(x.shape[1]):
        values = truth(x[0, i], x[1, i], x[2, i], x[3, i], x[4, i], x[5, i], x[6, i], x[7, i],
                       x[8, i], x[9, i], x[10, i], x[11, i], x[12, i])
        for k in range(12):
            out[k, i] = values[k]


PLANT_FIELDS = (
    "north_m", "east_m", "down_m", "height_m", "u_mps", "v_mps", "w_mps", "vn_mps", "ve_mps", "vd_mps",
    "roll_deg", "pitch_deg", "yaw_deg", "p_dps", "q_dps", "r_dps",
    *(f"thrust{i + 1}_n" for i in THRUSTERS), *(f"servo{i + 1}_deg" for i in THRUSTERS),
    "fx_thrust_n", "fz_thrust_n", "mx_thrust_nm", "my_thrust_nm", "mz_thrust_nm",
    "wind_n_mps", "wind_e_mps", "wind_d_mps", "airspeed_mps",
)


@njit(cache=True)
def plant_sample(x, act, wrench, wind, truth, out) -> None:
    """The PLANT_FIELDS values (degrees for angles) of the state x, in order, into `out`."""
    to_deg = 180.0 / math.pi
    out[0], out[1], out[2], out[3] = x[0], x[1], x[2], -x[2]
    out[4], out[5], out[6] = x[7], x[8], x[9]
    out[7], out[8], out[9] = truth[3], truth[4], truth[5]
    for j in range(6):
        out[10 + j] = truth[6 + j] * to_deg
    for i in range(4):
        out[16 + i] = act[i]
        out[20 + i] = act[4 + i] * to_deg
    out[24], out[25] = wrench[0], wrench[2]
    out[26], out[27], out[28] = wrench[3], wrench[4], wrench[5]
    out[29], out[30], out[31] = wind[0], wind[1], wind[2]
    an = truth[3] - wind[0]
    ae = truth[4] - wind[1]
    ad = truth[5] - wind[2]
    out[32] = math.sqrt(an * an + ae * ae + ad * ad)


class Airship:
    """One simulated airship: its state, actuators and wind, advanced one controller tick at a time.

    `x` and `act` are the state and actuator vectors (views of the N = 1 integrator columns).
    """

    def __init__(self, params: Params, wind: Wind | None = None,
                 initial: Mapping[str, float] | None = None) -> None:
        self.params = params
        self.model: Model = build_model(params)
        self.wind = wind or Wind(step_s=PHYSICS_STEP_S)
        if self.wind.n != 1:
            raise ValueError("Airship: the wind must be for one airship (n=1)")
        x, act = initial_state(initial, params)
        self.plant = PlantState(x[:, None].copy(), act[:, None].copy(), np.zeros((6, 1)))
        self.X, self.A, self.wrench = self.plant
        self.x, self.act = self.X[:, 0], self.A[:, 0]
        self.work = np.zeros((WORK_ROWS, 1))

    def advance(self, cmd: np.ndarray, dt: float) -> None:
        """Advance by dt under the actuator command (thrust 1..4 in N, servo 1..4 in rad)."""
        n = substeps(dt)
        advance(self.plant, np.asarray(cmd, dtype=float).reshape(N_ACT, 1), dt / n, n, RK4, self.wind.block(n),
                self.model, self.work)

    def truth(self) -> np.ndarray:
        """The true state in the controller's measurement layout."""
        out = np.empty(12)
        measure_truth(self.x, out)
        return out

    def fields(self, truth: np.ndarray | None = None) -> dict[str, float]:
        """Plant fields of a flight-log sample (true state, actuators, thruster wrench, wind)."""
        out = np.empty(len(PLANT_FIELDS))
        plant_sample(self.x, self.act, self.wrench[:, 0], self.wind.now()[:, 0],
                     self.truth() if truth is None else truth, out)
        return dict(zip(PLANT_FIELDS, out.tolist()))


class AirshipBatch:
    """N independent airships with one parameter set, advanced together (for Monte Carlo runs).

    `X` (13 x N) and `A` (8 x N) hold one airship per column; `threads` groups of columns are
    advanced in parallel, in steps of at most `step_s` (the wind's sample period) of the
    integrator `order` (sim.dynamics.RK4 or MIDPOINT).
    """

    def __init__(self, params: Params, wind: Wind, initial: Mapping[str, float] | None = None,
                 threads: int | None = None, order: int = RK4) -> None:
        if order not in (RK4, MIDPOINT):
            raise ValueError(f"order: {order} is neither RK4 ({RK4}) nor the midpoint method ({MIDPOINT})")
        self.params = params
        self.order = order
        self.step_s = wind.step_s
        self.model = build_model(params)
        self.wind = wind
        n = wind.n
        x0, a0 = initial_state(initial, params)
        self.X = np.tile(x0[:, None], (1, n))
        self.A = np.tile(a0[:, None], (1, n))
        self.wrench = np.zeros((6, n))
        self.threads = min(n, threads or len(os.sched_getaffinity(0)))  # default: one per core

    def __len__(self) -> int:
        return self.X.shape[1]

    def advance(self, cmds: np.ndarray, dt: float) -> None:
        """Advance every airship by dt under its row of `cmds` (N x 8)."""
        n = substeps(dt, self.step_s)
        advance_groups(PlantState(self.X, self.A, self.wrench), np.ascontiguousarray(np.asarray(cmds, dtype=float).T),
                       dt / n, n, self.order, self.wind.block(n), self.model, self.threads)
