"""The plant as objects: one airship (`Airship`) or N independent ones (`AirshipBatch`).

Both step the same compiled integrator (sim.dynamics) with a physics step of at most 10 ms
under the 50 Hz controller tick, and report their state in flight-log field names.
"""

from __future__ import annotations

import math
from typing import Mapping

import numpy as np

from sim.dynamics import N_ACT, N_STATE, WORK_SIZE, Model, advance, advance_batch, build_model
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


def initial_state(initial: Mapping[str, float] | None) -> tuple[np.ndarray, np.ndarray]:
    """State and actuator vectors from flight-log fields (scenario `initial`); the rest 0."""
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
    return x, act


def substeps(dt: float) -> int:
    """Number of physics steps (each at most PHYSICS_STEP_S) in one controller tick dt."""
    return max(1, math.ceil(dt / PHYSICS_STEP_S - 1e-9))


def true_measurement(x: np.ndarray) -> np.ndarray:
    """The controller's 12-vector (north, east, down, vn, ve, vd, roll, pitch, yaw, p, q, r) of x."""
    r = body_to_ned_matrix(x[3], x[4], x[5], x[6])
    vel_ned = np.array(r).reshape(3, 3) @ x[7:10]
    return np.concatenate([x[0:3], vel_ned, quaternion_to_euler(x[3], x[4], x[5], x[6]), x[10:13]])


class Airship:
    """One simulated airship: its state, actuators and wind, advanced one controller tick at a time."""

    def __init__(self, params: Params, wind: Wind | None = None,
                 initial: Mapping[str, float] | None = None) -> None:
        self.params = params
        self.model: Model = build_model(params)
        self.wind = wind or Wind(step_s=PHYSICS_STEP_S)
        if self.wind.n != 1:
            raise ValueError("Airship: the wind must be for one airship (n=1)")
        self.x, self.act = initial_state(initial)
        self.work = np.zeros(WORK_SIZE)
        self.wrench = np.zeros(12)

    def advance(self, cmd: np.ndarray, dt: float) -> None:
        """Advance by dt under the actuator command (thrust 1..4 in N, servo 1..4 in rad)."""
        n = substeps(dt)
        m = self.model
        advance(self.x, self.act, np.asarray(cmd, dtype=float), dt / n, n, self.wind.block(n)[0],
                m.scalars, m.inv_mass, m.j_a, m.positions, self.work, self.wrench)

    def truth(self) -> np.ndarray:
        """The true state in the controller's measurement layout."""
        return true_measurement(self.x)

    def fields(self, meas: np.ndarray | None = None) -> dict[str, float]:
        """Plant fields of a flight-log sample (true state, actuators, thruster wrench, wind)."""
        x, act = self.x, self.act
        m = self.truth() if meas is None else meas
        wind = self.wind.current[0]
        r = np.array(body_to_ned_matrix(x[3], x[4], x[5], x[6])).reshape(3, 3)
        airspeed = float(np.linalg.norm(x[7:10] - r.T @ wind))
        deg = math.degrees
        row = {
            "north_m": x[0], "east_m": x[1], "down_m": x[2], "height_m": -x[2],
            "u_mps": x[7], "v_mps": x[8], "w_mps": x[9],
            "vn_mps": m[3], "ve_mps": m[4], "vd_mps": m[5],
            "roll_deg": deg(m[6]), "pitch_deg": deg(m[7]), "yaw_deg": deg(m[8]),
            "p_dps": deg(x[10]), "q_dps": deg(x[11]), "r_dps": deg(x[12]),
            "fx_thrust_n": self.wrench[6], "fz_thrust_n": self.wrench[8],
            "mx_thrust_nm": self.wrench[9], "my_thrust_nm": self.wrench[10], "mz_thrust_nm": self.wrench[11],
            "wind_n_mps": wind[0], "wind_e_mps": wind[1], "wind_d_mps": wind[2],
            "airspeed_mps": airspeed,
        }
        for i in THRUSTERS:
            row[f"thrust{i + 1}_n"] = act[i]
            row[f"servo{i + 1}_deg"] = deg(act[4 + i])
        return row


class AirshipBatch:
    """N independent airships with one parameter set, advanced together (for Monte Carlo runs)."""

    def __init__(self, params: Params, wind: Wind, initial: Mapping[str, float] | None = None) -> None:
        self.params = params
        self.model = build_model(params)
        self.wind = wind
        n = wind.n
        x0, a0 = initial_state(initial)
        self.x = np.tile(x0, (n, 1))
        self.act = np.tile(a0, (n, 1))
        self.work = np.zeros((n, WORK_SIZE))
        self.wrench = np.zeros((n, 12))

    def __len__(self) -> int:
        return self.x.shape[0]

    def advance(self, cmds: np.ndarray, dt: float) -> None:
        """Advance every airship by dt under its row of `cmds` (N x 8)."""
        n = substeps(dt)
        winds = self.wind.block(n)
        m = self.model
        advance_batch(self.x, self.act, np.ascontiguousarray(cmds, dtype=float), dt / n, n, winds,
                      m.scalars, m.inv_mass, m.j_a, m.positions, self.work, self.wrench)
