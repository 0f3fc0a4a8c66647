"""Equations of motion (eq 2.10) and their fixed-step integration (RK4, or the explicit midpoint
method), for N airships at once.

Arrays hold one airship per column (structure of arrays), so the compiled loops over airships
run on SIMD lanes. State x (13 x N): north, east, down [m]; attitude quaternion body->NED
(w, x, y, z); body velocity over ground u, v, w [m/s]; body rates p, q, r [rad/s]. Actuators
(8 x N): thrust 1..4 [N], servo angle 1..4 [rad]. Commands (8 x N): the same, commanded.
One airship is N = 1.

Within one physics step the thrusters' force and moment are held at their values at the middle
of the step (their lag and rate limit are integrated exactly), the gyroscopic moment follows the
body rates at every stage, and the wind moves linearly from its value at the start of the
step to its value at the end.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from accel.jit import FASTMATH, njit, prange
from accel.numba_internals import NO_REFCOUNT
from sim.forces import (
    gravity_buoyancy,
    hull_viscous,
    munk_moment,
    rotational_damping,
    rotational_inertial_moment,
    translational_inertial_force,
    wind_coupling_force,
)
from sim.frames import body_to_ned_matrix, quaternion_rate
from sim.hull import planform_centroid_x
from sim.params import Params
from sim.thrusters import (
    gyroscopic_moment,
    propeller_speed,
    reaction_torque,
    reaction_torque_body,
    servo_cos_sin,
    servo_step,
    thrust_lag,
    thruster_force,
)
from sim.wind import WindBlock, wind_at

N_STATE, N_ACT = 13, 8
# Rows of the per-step drive: the thrusters' held wrench, per-thruster gyro data
# (I_t omega_prop, cos alpha, sin alpha, alpha rate), the stage's wind and its acceleration (NED).
D_WRENCH, D_GYRO, D_WIND, D_WIND_ACC, N_DRIVE = 0, 6, 22, 25, 28
# Rows of the work array: four RK4 stage derivatives, the stage state, the drive, the step's winds,
# the pose before the step of an airship resting on the ground.
W_STAGE, W_DRIVE = 4 * N_STATE, 5 * N_STATE
W_WINDS = W_DRIVE + N_DRIVE  # the wind at the step's start and end (3 rows each)
W_REST = W_WINDS + 6  # resting (1.0 or 0.0), north, east, attitude quaternion
WORK_ROWS = W_REST + 7

# The integrators `advance` steps with, by their order.
MIDPOINT, RK4 = 2, 4

# Indices into the packed scalar vector of a Model.
(P_M, P_MD, P_G, P_A11, P_A22, P_RX, P_RY, P_RZ, P_KN, P_KA, P_XP, P_KOMEGA,
 P_TAU, P_TMAX, P_OMEGA, P_KQ, P_IT, P_SMAX, P_SRATE, P_GYRO, P_REACT, N_P) = range(22)


class Model(NamedTuple):
    """A parameter set packed for the compiled integrator."""

    scalars: np.ndarray  # indexed by the P_* constants
    inv_mass: np.ndarray  # inverse of the apparent mass matrix, eq 2.4 (6 x 6)
    j_a: np.ndarray  # J + A_J, flat 3 x 3 (eq 2.4-2.5)
    positions: np.ndarray  # thruster positions, body frame (4 x 3)


class PlantState(NamedTuple):
    """The airships' state, one per column: x (13 x N), actuators (8 x N), and the thrusters'
    wrench (6 x N, a logged field: 6 x 0 when nothing is logged, and it is not computed)."""

    x: np.ndarray
    act: np.ndarray
    wrench: np.ndarray


def skew(a: np.ndarray) -> np.ndarray:
    """The skew-symmetric matrix a^x with a^x b = a x b."""
    return np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]], dtype=float)


def apparent_mass_matrix(params: Params) -> np.ndarray:
    """M_bar_a of eq 2.4: true and added mass and inertia, with the CG offset coupling."""
    m, rcg = params.mass, np.array(params.r_cg)
    a_m = np.diag([params.m11, params.m22, params.m22])
    a_j = np.diag([0.0, params.m33, params.m33])
    top = np.hstack([m * np.eye(3) + a_m, -m * skew(rcg)])
    bottom = np.hstack([m * skew(rcg), params.inertia + a_j])
    return np.vstack([top, bottom])


def build_model(params: Params) -> Model:
    """Pack `params` for the integrator."""
    p = np.zeros(N_P)
    p[P_M], p[P_MD], p[P_G] = params.mass, params.rho * params.volume, params.g
    p[P_A11], p[P_A22] = params.m11, params.m22
    p[P_RX], p[P_RY], p[P_RZ] = params.r_cg
    p[P_KN] = 0.5 * params.rho * params.A_p * params.eta * params.C_d
    p[P_KA] = 0.5 * params.rho * params.A_f * params.C_A0
    p[P_XP] = planform_centroid_x()
    p[P_KOMEGA] = params.k_omega
    p[P_TAU], p[P_TMAX], p[P_KQ], p[P_IT] = params.tau_thrust, params.thrust_max, params.k_Q, params.I_t
    p[P_OMEGA] = 1.0 / math.sqrt(params.k_T)  # omega_prop per sqrt(N) of thrust, eq 2.24
    p[P_SMAX], p[P_SRATE] = params.servo_max, params.servo_rate
    p[P_GYRO], p[P_REACT] = params.gyroscopic, params.reaction_torque
    j_a = params.inertia + np.diag([0.0, params.m33, params.m33])
    return Model(p, np.linalg.inv(apparent_mass_matrix(params)), j_a.ravel().copy(),
                 params.positions.copy())


def kinetic_energy(params: Params, x: np.ndarray) -> float:
    """1/2 nu^T M_bar_a nu: the kinetic energy of the body and its added mass (case V1), for one
    airship's state vector."""
    nu = np.asarray(x)[7:13]
    return 0.5 * float(nu @ apparent_mass_matrix(params) @ nu)


@njit(cache=True, fastmath=FASTMATH, inline="always")
def _gyroscopic_sum(drive, i, p, q, r):
    """n_M of airship i: the four thrusters' gyroscopic moments, eq 2.31 (written out: the
    vectoriser wants no inner loop)."""
    a0, a1, a2 = gyroscopic_moment(drive[D_GYRO, i], drive[D_GYRO + 1, i], drive[D_GYRO + 2, i],
                                   drive[D_GYRO + 3, i], p, q, r)
    b0, b1, b2 = gyroscopic_moment(drive[D_GYRO + 4, i], drive[D_GYRO + 5, i], drive[D_GYRO + 6, i],
                                   drive[D_GYRO + 7, i], p, q, r)
    c0, c1, c2 = gyroscopic_moment(drive[D_GYRO + 8, i], drive[D_GYRO + 9, i], drive[D_GYRO + 10, i],
                                   drive[D_GYRO + 11, i], p, q, r)
    d0, d1, d2 = gyroscopic_moment(drive[D_GYRO + 12, i], drive[D_GYRO + 13, i], drive[D_GYRO + 14, i],
                                   drive[D_GYRO + 15, i], p, q, r)
    return a0 + b0 + c0 + d0, a1 + b1 + c1 + d1, a2 + b2 + c2 + d2


@njit(cache=True, fastmath=FASTMATH)
def derivative(x, drive, sc, inv_mass, j_a, out):
    """dx/dt of every airship (column) of x: kinematics and eq 2.10, written to `out`.

    `drive` holds each airship's thruster wrench over the step (f_T and n_T + n_Q), its gyro
    data for n_M (eq 2.31) and the stage's wind and wind acceleration in NED.
    """
    m, m_d, m11, m22 = sc[P_M], sc[P_MD], sc[P_A11], sc[P_A22]
    rx, ry, rz, g = sc[P_RX], sc[P_RY], sc[P_RZ], sc[P_G]
    k_n, k_a, x_p, k_omega = sc[P_KN], sc[P_KA], sc[P_XP], sc[P_KOMEGA]
    ja = (j_a[0], j_a[1], j_a[2], j_a[3], j_a[4], j_a[5], j_a[6], j_a[7], j_a[8])
    # M_bar_a^-1 in locals: loop invariants the vectoriser can keep in registers
    i00, i01, i02, i03, i04, i05 = inv_mass[0, 0], inv_mass[0, 1], inv_mass[0, 2], inv_mass[0, 3], inv_mass[0, 4], inv_mass[0, 5]
    i10, i11, i12, i13, i14, i15 = inv_mass[1, 0], inv_mass[1, 1], inv_mass[1, 2], inv_mass[1, 3], inv_mass[1, 4], inv_mass[1, 5]
    i20, i21, i22, i23, i24, i25 = inv_mass[2, 0], inv_mass[2, 1], inv_mass[2, 2], inv_mass[2, 3], inv_mass[2, 4], inv_mass[2, 5]
    i30, i31, i32, i33, i34, i35 = inv_mass[3, 0], inv_mass[3, 1], inv_mass[3, 2], inv_mass[3, 3], inv_mass[3, 4], inv_mass[3, 5]
    i40, i41, i42, i43, i44, i45 = inv_mass[4, 0], inv_mass[4, 1], inv_mass[4, 2], inv_mass[4, 3], inv_mass[4, 4], inv_mass[4, 5]
    i50, i51, i52, i53, i54, i55 = inv_mass[5, 0], inv_mass[5, 1], inv_mass[5, 2], inv_mass[5, 3], inv_mass[5, 4], inv_mass[5, 5]
    for i in range(x.shape[1]):
        q0, q1, q2, q3 = x[3, i], x[4, i], x[5, i], x[6, i]
        u, v, w, p, q, r = x[7, i], x[8, i], x[9, i], x[10, i], x[11, i], x[12, i]
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = body_to_ned_matrix(q0, q1, q2, q3)
        wn0, wn1, wn2 = drive[D_WIND, i], drive[D_WIND + 1, i], drive[D_WIND + 2, i]
        wa0, wa1, wa2 = drive[D_WIND_ACC, i], drive[D_WIND_ACC + 1, i], drive[D_WIND_ACC + 2, i]
        wu = r00 * wn0 + r10 * wn1 + r20 * wn2
        wv = r01 * wn0 + r11 * wn1 + r21 * wn2
        ww = r02 * wn0 + r12 * wn1 + r22 * wn2
        au = r00 * wa0 + r10 * wa1 + r20 * wa2
        av = r01 * wa0 + r11 * wa1 + r21 * wa2
        aw = r02 * wa0 + r12 * wa1 + r22 * wa2
        ur, vr, wr = u - wu, v - wv, w - ww

        f0, f1, f2 = translational_inertial_force(m, m11, m22, rx, ry, rz, u, v, w, p, q, r)
        c0, c1, c2 = wind_coupling_force(m_d, m11, m22, wu, wv, ww, au, av, aw, p, q, r)
        gf0, gf1, gf2, gn0, gn1, gn2 = gravity_buoyancy(m, m_d, g, rx, ry, rz, r20, r21, r22)
        vf0, vf1, vf2, vn0, vn1, vn2 = hull_viscous(k_n, k_a, x_p, ur, vr, wr, p, q, r)
        n0, n1, n2 = rotational_inertial_moment(m, rx, ry, rz, ja, u, v, w, p, q, r)
        k0, k1, k2 = munk_moment(m_d, m11, m22, ur, vr, wr)
        d0, d1, d2 = rotational_damping(k_omega, q, r)
        g0, g1, g2 = _gyroscopic_sum(drive, i, p, q, r)

        rhs0 = f0 + c0 + gf0 + vf0 + drive[D_WRENCH, i]
        rhs1 = f1 + c1 + gf1 + vf1 + drive[D_WRENCH + 1, i]
        rhs2 = f2 + c2 + gf2 + vf2 + drive[D_WRENCH + 2, i]
        rhs3 = n0 + k0 + gn0 + vn0 + d0 + g0 + drive[D_WRENCH + 3, i]
        rhs4 = n1 + k1 + gn1 + vn1 + d1 + g1 + drive[D_WRENCH + 4, i]
        rhs5 = n2 + k2 + gn2 + vn2 + d2 + g2 + drive[D_WRENCH + 5, i]

        out[0, i] = r00 * u + r01 * v + r02 * w
        out[1, i] = r10 * u + r11 * v + r12 * w
        out[2, i] = r20 * u + r21 * v + r22 * w
        out[3, i], out[4, i], out[5, i], out[6, i] = quaternion_rate(q0, q1, q2, q3, p, q, r)
        out[7, i] = i00 * rhs0 + i01 * rhs1 + i02 * rhs2 + i03 * rhs3 + i04 * rhs4 + i05 * rhs5
        out[8, i] = i10 * rhs0 + i11 * rhs1 + i12 * rhs2 + i13 * rhs3 + i14 * rhs4 + i15 * rhs5
        out[9, i] = i20 * rhs0 + i21 * rhs1 + i22 * rhs2 + i23 * rhs3 + i24 * rhs4 + i25 * rhs5
        out[10, i] = i30 * rhs0 + i31 * rhs1 + i32 * rhs2 + i33 * rhs3 + i34 * rhs4 + i35 * rhs5
        out[11, i] = i40 * rhs0 + i41 * rhs1 + i42 * rhs2 + i43 * rhs3 + i44 * rhs4 + i45 * rhs5
        out[12, i] = i50 * rhs0 + i51 * rhs1 + i52 * rhs2 + i53 * rhs3 + i54 * rhs4 + i55 * rhs5


@njit(cache=True, **NO_REFCOUNT, fastmath=FASTMATH, inline="always")
def _thruster_step(act, cmd, drive, i, t, h, per_h, decay, t_max, s_max, s_rate, omega, k_q, i_t,
                   react, gyro, rx, ry, rz):
    """Thruster t of airship i over one step: its thrust and servo moved on in `act`, its gyro
    data into `drive`; returns its held force and moment (body frame, at the step's middle)."""
    t_old, a_old = act[t, i], act[4 + t, i]
    t_new = thrust_lag(t_old, min(t_max, max(0.0, cmd[t, i])), decay)
    a_new = servo_step(a_old, cmd[4 + t, i], s_max, s_rate, h)
    act[t, i], act[4 + t, i] = t_new, a_new
    t_mid = 0.5 * (t_old + t_new)
    c, s = servo_cos_sin(0.5 * (a_old + a_new))
    fx, fy, fz = thruster_force(t_mid, c, s)
    spin_rate = (propeller_speed(t_new, omega) - propeller_speed(t_old, omega)) * per_h
    q0, q1, q2 = reaction_torque_body(react * reaction_torque(t_mid, spin_rate, k_q, i_t), c, s)
    g = D_GYRO + 4 * t
    drive[g, i] = gyro * propeller_speed(t_mid, omega)
    drive[g + 1, i] = c
    drive[g + 2, i] = s
    drive[g + 3, i] = (a_new - a_old) * per_h
    return fx, fy, fz, ry * fz - rz * fy + q0, rz * fx - rx * fz + q1, rx * fy - ry * fx + q2


@njit(cache=True, **NO_REFCOUNT, fastmath=FASTMATH)
def actuate(act, cmd, h, decay, sc, positions, drive):
    """Advance thrusters and servos by one step h; set the step's thruster wrench and gyro data.

    Thrust follows a first-order lag to its command saturated to [0, thrust_max]; servos move
    toward their command within +-servo_max at most servo_rate. The force and moment held over
    the step are those at its middle; the reaction torque's inertial part uses the change of
    omega_prop over the step (eq 2.35). `decay` = exp(-h / tau_thrust).

    The four thrusters are spelled out and their wrench summed in registers, so that the loop
    over airships runs on SIMD lanes (1/h is taken once: under numba's default error model a
    division brings a zero check that keeps the loop scalar).
    """
    t_max, s_max, s_rate, omega, k_q = sc[P_TMAX], sc[P_SMAX], sc[P_SRATE], sc[P_OMEGA], sc[P_KQ]
    i_t, react, gyro, per_h = sc[P_IT], sc[P_REACT], sc[P_GYRO] * sc[P_IT], 1.0 / h
    x0, y0, z0 = positions[0, 0], positions[0, 1], positions[0, 2]
    x1, y1, z1 = positions[1, 0], positions[1, 1], positions[1, 2]
    x2, y2, z2 = positions[2, 0], positions[2, 1], positions[2, 2]
    x3, y3, z3 = positions[3, 0], positions[3, 1], positions[3, 2]
    for i in range(act.shape[1]):
        a = _thruster_step(act, cmd, drive, i, 0, h, per_h, decay, t_max, s_max, s_rate, omega,
                           k_q, i_t, react, gyro, x0, y0, z0)
        b = _thruster_step(act, cmd, drive, i, 1, h, per_h, decay, t_max, s_max, s_rate, omega,
                           k_q, i_t, react, gyro, x1, y1, z1)
        c = _thruster_step(act, cmd, drive, i, 2, h, per_h, decay, t_max, s_max, s_rate, omega,
                           k_q, i_t, react, gyro, x2, y2, z2)
        d = _thruster_step(act, cmd, drive, i, 3, h, per_h, decay, t_max, s_max, s_rate, omega,
                           k_q, i_t, react, gyro, x3, y3, z3)
        for j in range(6):
            drive[D_WRENCH + j, i] = a[j] + b[j] + c[j] + d[j]


@njit(cache=True, fastmath=FASTMATH)
def note_resting(x, rest):
    """Before a step: which airships rest on the ground (at height 0), and their place and
    attitude, whose heading the ground holds (`ground_contact`)."""
    for i in range(x.shape[1]):
        rest[0, i] = 1.0 if x[2, i] >= 0.0 else 0.0
        rest[1, i], rest[2, i] = x[0, i], x[1, i]
        for j in range(4):
            rest[3 + j, i] = x[3 + j, i]


@njit(cache=True, fastmath=FASTMATH)
def ground_contact(x, rest):
    """The ground is at height 0: an airship cannot go below it. One that touches it without
    climbing rests on its gondola: the ground stops it (velocity and rates zeroed, the
    scenario-format.md rule for the downward velocity extended to friction) and holds it level
    at its heading; one that rested there before the step (`note_resting`) keeps its place and
    heading, so that it does not creep by what the step integrated before the ground stopped it.
    It lifts off as soon as its thrust makes it climb."""
    for i in range(x.shape[1]):
        if x[2, i] < 0.0:
            continue
        x[2, i] = 0.0
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = body_to_ned_matrix(x[3, i], x[4, i], x[5, i], x[6, i])
        if r20 * x[7, i] + r21 * x[8, i] + r22 * x[9, i] < 0.0:
            continue  # climbing away
        if rest[0, i] > 0.5:
            x[0, i], x[1, i] = rest[1, i], rest[2, i]
            r00, r01, r02, r10, r11, r12, r20, r21, r22 = body_to_ned_matrix(
                rest[3, i], rest[4, i], rest[5, i], rest[6, i])
        half_yaw = 0.5 * math.atan2(r10, r00)
        x[3, i], x[4, i], x[5, i], x[6, i] = math.cos(half_yaw), 0.0, 0.0, math.sin(half_yaw)
        for j in range(7, 13):
            x[j, i] = 0.0


@njit(cache=True, fastmath=FASTMATH)
def _set_wind_acceleration(drive, wind0, wind1, h):
    """The drive's wind acceleration over the step: the wind moves linearly from wind0 to wind1."""
    for j in range(3):
        for i in range(drive.shape[1]):
            drive[D_WIND_ACC + j, i] = (wind1[j, i] - wind0[j, i]) / h


@njit(cache=True, fastmath=FASTMATH)
def _set_stage_wind(drive, wind0, c, h):
    """The drive's wind at the stage time t0 + c h (after `_set_wind_acceleration`)."""
    for j in range(3):
        for i in range(drive.shape[1]):
            drive[D_WIND + j, i] = wind0[j, i] + c * h * drive[D_WIND_ACC + j, i]


@njit(cache=True, fastmath=FASTMATH)
def _stage_state(x, ch, k, xs):
    """The stage state xs = x + ch k of every airship (ch: the stage's fraction of the step
    times its length)."""
    for j in range(N_STATE):
        for i in range(x.shape[1]):
            xs[j, i] = x[j, i] + ch * k[j, i]


@njit(cache=True, fastmath=FASTMATH)
def _normalise_attitude(x):
    """Every airship's attitude quaternion back to unit length after a step."""
    for i in range(x.shape[1]):
        norm = math.sqrt(x[3, i] ** 2 + x[4, i] ** 2 + x[5, i] ** 2 + x[6, i] ** 2)
        for j in range(3, 7):
            x[j, i] /= norm


@njit(cache=True, fastmath=FASTMATH)
def rk4_step(x, h, wind0, wind1, sc, inv_mass, j_a, work):
    """One classical RK4 step of length h for every airship, the wind moving from wind0 to wind1.

    `work` holds the four stage derivatives, the stage state and the drive (rows up to W_WINDS).
    """
    drive = work[W_DRIVE:W_WINDS]
    xs = work[W_STAGE:W_DRIVE]
    _set_wind_acceleration(drive, wind0, wind1, h)
    _set_stage_wind(drive, wind0, 0.0, h)
    derivative(x, drive, sc, inv_mass, j_a, work[0:N_STATE])
    for stage in range(1, 4):
        c = 1.0 if stage == 3 else 0.5
        _stage_state(x, c * h, work[(stage - 1) * N_STATE:stage * N_STATE], xs)
        if stage != 2:  # stage 2 is at the step's middle, as stage 1 was
            _set_stage_wind(drive, wind0, c, h)
        derivative(xs, drive, sc, inv_mass, j_a, work[stage * N_STATE:(stage + 1) * N_STATE])
    for j in range(N_STATE):
        for i in range(x.shape[1]):
            x[j, i] += h / 6.0 * (work[j, i] + 2.0 * work[N_STATE + j, i] + 2.0 * work[2 * N_STATE + j, i]
                                  + work[3 * N_STATE + j, i])
    _normalise_attitude(x)


@njit(cache=True, fastmath=FASTMATH)
def midpoint_step(x, h, wind0, wind1, sc, inv_mass, j_a, work):
    """One explicit midpoint step (second-order Runge-Kutta) of length h for every airship: the
    derivative at the start takes the state to the step's middle, and the derivative there
    advances it. `rk4_step`'s arguments; Monte Carlo flights use it (flight.montecarlo)."""
    drive = work[W_DRIVE:W_WINDS]
    xs = work[W_STAGE:W_DRIVE]
    _set_wind_acceleration(drive, wind0, wind1, h)
    _set_stage_wind(drive, wind0, 0.0, h)
    derivative(x, drive, sc, inv_mass, j_a, work[0:N_STATE])
    _stage_state(x, 0.5 * h, work[0:N_STATE], xs)
    _set_stage_wind(drive, wind0, 0.5, h)
    derivative(xs, drive, sc, inv_mass, j_a, work[N_STATE:2 * N_STATE])
    for j in range(N_STATE):  # in place (`_stage_state` onto x itself would alias its arguments)
        for i in range(x.shape[1]):
            x[j, i] += h * work[N_STATE + j, i]
    _normalise_attitude(x)


@njit(cache=True, fastmath=FASTMATH)
def thruster_wrench_now(x, drive, out):
    """Every airship's thruster force and moment at the state x (f_T; n_T + n_Q + n_M, eq 2.7)."""
    for i in range(x.shape[1]):
        g0, g1, g2 = _gyroscopic_sum(drive, i, x[10, i], x[11, i], x[12, i])
        for j in range(6):
            out[j, i] = drive[D_WRENCH + j, i]
        out[3, i] += g0
        out[4, i] += g1
        out[5, i] += g2


@njit(cache=True, fastmath=FASTMATH, nogil=True)
def advance(plant, cmd, h, n_steps, order, wind, model, work):
    """Advance every airship of `plant` (a PlantState) by n_steps physics steps of length h under
    the commands `cmd` (8 x N), each an RK4 step (`order` RK4) or a midpoint step (MIDPOINT), for
    the `model`, in the wind `wind` (a `sim.wind.WindBlock` whose boundary 0 is now); `work`
    (WORK_ROWS x N) is scratch. The plant's `wrench` receives the thrusters' force and moment
    at the end, gyroscopic moment included, unless it has no columns.
    """
    x, act, sc = plant.x, plant.act, model.scalars
    decay = math.exp(-h / sc[P_TAU])
    drive = work[W_DRIVE:W_WINDS]
    wind0, wind1 = work[W_WINDS:W_WINDS + 3], work[W_WINDS + 3:W_REST]
    rest = work[W_REST:WORK_ROWS]
    for s in range(n_steps):
        actuate(act, cmd, h, decay, sc, model.positions, drive)
        wind_at(wind.mean, wind.gusts, wind.phase, wind.every, s, wind0)
        wind_at(wind.mean, wind.gusts, wind.phase, wind.every, s + 1, wind1)
        note_resting(x, rest)
        if order == MIDPOINT:
            midpoint_step(x, h, wind0, wind1, sc, model.inv_mass, model.j_a, work)
        else:
            rk4_step(x, h, wind0, wind1, sc, model.inv_mass, model.j_a, work)
        ground_contact(x, rest)
    if plant.wrench.shape[1]:
        thruster_wrench_now(x, drive, plant.wrench)


@njit(cache=True, parallel=True)
def advance_groups(plant, cmd, h, n_steps, order, wind, model, groups):
    """`advance` with the airships split into `groups` of columns, one thread each; each group
    runs on contiguous copies of its columns (the loops vectorise on contiguous rows only)."""
    n = plant.x.shape[1]
    for g in prange(groups):
        lo, hi = g * n // groups, (g + 1) * n // groups
        part = PlantState(np.ascontiguousarray(plant.x[:, lo:hi]), np.ascontiguousarray(plant.act[:, lo:hi]),
                          np.empty((6, hi - lo)))
        part_wind = WindBlock(np.ascontiguousarray(wind.mean[:, lo:hi]),
                              np.ascontiguousarray(wind.gusts[:, :, lo:hi]), wind.phase, wind.every)
        advance(part, np.ascontiguousarray(cmd[:, lo:hi]), h, n_steps, order, part_wind, model,
                np.zeros((WORK_ROWS, hi - lo)))
        plant.x[:, lo:hi] = part.x
        plant.act[:, lo:hi] = part.act
        plant.wrench[:, lo:hi] = part.wrench
