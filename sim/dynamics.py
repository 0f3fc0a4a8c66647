"""Equations of motion (eq 2.10) and their fixed-step RK4 integration, for one or many airships.

State x (13): north, east, down [m]; attitude quaternion body->NED (w, x, y, z); body velocity
over ground u, v, w [m/s]; body rates p, q, r [rad/s]. Actuators a (8): thrust 1..4 [N], servo
angle 1..4 [rad]. Commands c (8): thrust and servo commands, same units.

Within one physics step the thrusters' force and moment are held at their values at the middle
of the step (their lag and rate limit are integrated exactly), the gyroscopic moment follows the
body rates at every RK4 stage, and the wind moves linearly from its value at the start of the
step to its value at the end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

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
    servo_step,
    thrust_lag,
    thruster_force,
)

N_STATE, N_ACT = 13, 8
X_POS, X_QUAT, X_VEL, X_RATE = slice(0, 3), slice(3, 7), slice(7, 10), slice(10, 13)
WORK_SIZE = 4 * N_STATE + N_STATE + 16  # RK4 stages, stage state, per-thruster gyro data
_STAGE = 4 * N_STATE  # offset of the stage state in the work array
_GYRO = 5 * N_STATE  # offset of the gyro data in the work array

# Indices into the packed scalar vector of a Model.
(P_M, P_MD, P_G, P_A11, P_A22, P_RX, P_RY, P_RZ, P_KN, P_KA, P_XP, P_KOMEGA,
 P_TAU, P_TMAX, P_KT, P_KQ, P_IT, P_SMAX, P_SRATE, P_GYRO, P_REACT, N_P) = range(22)


@dataclass(frozen=True)
class Model:
    """A parameter set packed for the compiled integrator."""

    scalars: np.ndarray  # indexed by the P_* constants
    inv_mass: np.ndarray  # inverse of the apparent mass matrix, eq 2.4 (6 x 6)
    j_a: np.ndarray  # J + A_J, flat 3 x 3 (eq 2.4-2.5)
    positions: np.ndarray  # thruster positions, body frame (4 x 3)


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
    p[P_TAU], p[P_TMAX], p[P_KT], p[P_KQ], p[P_IT] = (
        params.tau_thrust, params.thrust_max, params.k_T, params.k_Q, params.I_t)
    p[P_SMAX], p[P_SRATE] = params.servo_max, params.servo_rate
    p[P_GYRO], p[P_REACT] = params.gyroscopic, params.reaction_torque
    j_a = params.inertia + np.diag([0.0, params.m33, params.m33])
    return Model(p, np.linalg.inv(apparent_mass_matrix(params)), j_a.ravel().copy(),
                 params.positions.copy())


def kinetic_energy(params: Params, x: np.ndarray) -> float:
    """1/2 nu^T M_bar_a nu: the kinetic energy of the body and its added mass (case V1)."""
    nu = np.asarray(x)[7:13]
    return 0.5 * float(nu @ apparent_mass_matrix(params) @ nu)


@njit(cache=True, fastmath=True)
def derivative(x, x0, wrench, gyro, g0_, wn0, wn1, wn2, wa0, wa1, wa2, sc, inv_mass, j_a, out, o0):
    """dx/dt: kinematics and eq 2.10 for the state x[x0:x0+13], written to out[o0:o0+13].

    `wrench` is the thrusters' force and moment held over the step (f_T and n_T + n_Q),
    gyro[g0_:g0_+16] the per-thruster (I_t omega_prop, cos alpha, sin alpha, alpha_rate) for
    n_M (eq 2.31), (wn*) the wind and (wa*) its acceleration in NED.
    """
    q0, q1, q2, q3 = x[x0 + 3], x[x0 + 4], x[x0 + 5], x[x0 + 6]
    u, v, w = x[x0 + 7], x[x0 + 8], x[x0 + 9]
    p, q, r = x[x0 + 10], x[x0 + 11], x[x0 + 12]
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = body_to_ned_matrix(q0, q1, q2, q3)
    wu = r00 * wn0 + r10 * wn1 + r20 * wn2
    wv = r01 * wn0 + r11 * wn1 + r21 * wn2
    ww = r02 * wn0 + r12 * wn1 + r22 * wn2
    au = r00 * wa0 + r10 * wa1 + r20 * wa2
    av = r01 * wa0 + r11 * wa1 + r21 * wa2
    aw = r02 * wa0 + r12 * wa1 + r22 * wa2
    ur, vr, wr = u - wu, v - wv, w - ww
    m, m_d, m11, m22 = sc[P_M], sc[P_MD], sc[P_A11], sc[P_A22]
    rx, ry, rz = sc[P_RX], sc[P_RY], sc[P_RZ]

    f0, f1, f2 = translational_inertial_force(m, m11, m22, rx, ry, rz, u, v, w, p, q, r)
    c0, c1, c2 = wind_coupling_force(m_d, m11, m22, wu, wv, ww, au, av, aw, p, q, r)
    gf0, gf1, gf2, gn0, gn1, gn2 = gravity_buoyancy(m, m_d, sc[P_G], rx, ry, rz, r20, r21, r22)
    vf0, vf1, vf2, vn0, vn1, vn2 = hull_viscous(sc[P_KN], sc[P_KA], sc[P_XP], ur, vr, wr, p, q, r)
    n0, n1, n2 = rotational_inertial_moment(m, rx, ry, rz, j_a, u, v, w, p, q, r)
    k0, k1, k2 = munk_moment(m_d, m11, m22, ur, vr, wr)
    d0, d1, d2 = rotational_damping(sc[P_KOMEGA], q, r)
    g0 = g1 = g2 = 0.0
    for i in range(4):
        j = g0_ + 4 * i
        a, b, c = gyroscopic_moment(gyro[j], gyro[j + 1], gyro[j + 2], gyro[j + 3], p, q, r)
        g0 += a
        g1 += b
        g2 += c

    rhs0 = f0 + c0 + gf0 + vf0 + wrench[0]
    rhs1 = f1 + c1 + gf1 + vf1 + wrench[1]
    rhs2 = f2 + c2 + gf2 + vf2 + wrench[2]
    rhs3 = n0 + k0 + gn0 + vn0 + d0 + g0 + wrench[3]
    rhs4 = n1 + k1 + gn1 + vn1 + d1 + g1 + wrench[4]
    rhs5 = n2 + k2 + gn2 + vn2 + d2 + g2 + wrench[5]

    out[o0] = r00 * u + r01 * v + r02 * w
    out[o0 + 1] = r10 * u + r11 * v + r12 * w
    out[o0 + 2] = r20 * u + r21 * v + r22 * w
    out[o0 + 3], out[o0 + 4], out[o0 + 5], out[o0 + 6] = quaternion_rate(q0, q1, q2, q3, p, q, r)
    for i in range(6):
        out[o0 + 7 + i] = (inv_mass[i, 0] * rhs0 + inv_mass[i, 1] * rhs1 + inv_mass[i, 2] * rhs2
                      + inv_mass[i, 3] * rhs3 + inv_mass[i, 4] * rhs4 + inv_mass[i, 5] * rhs5)


@njit(cache=True, fastmath=True)
def actuate(act, cmd, h, decay, sc, positions, wrench, gyro, g0):
    """Advance thrusters and servos by one step h; set the step's thruster wrench and gyro data.

    Thrust follows a first-order lag to its command saturated to [0, thrust_max]; servos move
    toward their command within +-servo_max at most servo_rate. The reaction torque's inertial
    part uses the change of omega_prop over the step (eq 2.35). `decay` = exp(-h / tau_thrust);
    the gyro data go to gyro[g0:g0+16].
    """
    for j in range(6):
        wrench[j] = 0.0
    for i in range(4):
        t_old, a_old = act[i], act[4 + i]
        t_new = thrust_lag(t_old, min(sc[P_TMAX], max(0.0, cmd[i])), decay)
        a_new = servo_step(a_old, cmd[4 + i], sc[P_SMAX], sc[P_SRATE], h)
        act[i], act[4 + i] = t_new, a_new
        t_mid, a_mid = 0.5 * (t_old + t_new), 0.5 * (a_old + a_new)
        c, s = math.cos(a_mid), math.sin(a_mid)
        fx, fy, fz = thruster_force(t_mid, c, s)
        rx, ry, rz = positions[i, 0], positions[i, 1], positions[i, 2]
        spin_rate = (propeller_speed(t_new, sc[P_KT]) - propeller_speed(t_old, sc[P_KT])) / h
        torque = sc[P_REACT] * reaction_torque(t_mid, spin_rate, sc[P_KQ], sc[P_IT])
        q0, q1, q2 = reaction_torque_body(torque, c, s)
        wrench[0] += fx
        wrench[1] += fy
        wrench[2] += fz
        wrench[3] += ry * fz - rz * fy + q0
        wrench[4] += rz * fx - rx * fz + q1
        wrench[5] += rx * fy - ry * fx + q2
        j = g0 + 4 * i
        gyro[j] = sc[P_GYRO] * sc[P_IT] * propeller_speed(t_mid, sc[P_KT])
        gyro[j + 1] = c
        gyro[j + 2] = s
        gyro[j + 3] = (a_new - a_old) / h


@njit(cache=True, fastmath=True)
def ground_contact(x):
    """The ground is at height 0: the airship cannot go below it; touching it zeroes the
    downward velocity (scenario-format.md)."""
    if x[2] < 0.0:
        return
    x[2] = 0.0
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = body_to_ned_matrix(x[3], x[4], x[5], x[6])
    u, v, w = x[7], x[8], x[9]
    vd = r20 * u + r21 * v + r22 * w
    if vd > 0.0:
        x[7] -= r20 * vd
        x[8] -= r21 * vd
        x[9] -= r22 * vd


@njit(cache=True, fastmath=True)
def rk4_step(x, h, wrench, wind0, wind1, sc, inv_mass, j_a, work):
    """One classical RK4 step of length h with the wind moving from wind0 to wind1.

    `work` holds the four stage derivatives, the stage state and the step's gyro data.
    """
    a0, a1, a2 = (wind1[0] - wind0[0]) / h, (wind1[1] - wind0[1]) / h, (wind1[2] - wind0[2]) / h
    derivative(x, 0, wrench, work, _GYRO, wind0[0], wind0[1], wind0[2], a0, a1, a2,
               sc, inv_mass, j_a, work, 0)
    for stage in range(1, 4):
        c = 1.0 if stage == 3 else 0.5
        prev = (stage - 1) * N_STATE
        for j in range(N_STATE):
            work[_STAGE + j] = x[j] + c * h * work[prev + j]
        derivative(work, _STAGE, wrench, work, _GYRO,
                   wind0[0] + c * h * a0, wind0[1] + c * h * a1, wind0[2] + c * h * a2,
                   a0, a1, a2, sc, inv_mass, j_a, work, stage * N_STATE)
    for j in range(N_STATE):
        x[j] += h / 6.0 * (work[j] + 2.0 * work[N_STATE + j] + 2.0 * work[2 * N_STATE + j]
                           + work[3 * N_STATE + j])
    norm = math.sqrt(x[3] ** 2 + x[4] ** 2 + x[5] ** 2 + x[6] ** 2)
    for j in range(3, 7):
        x[j] /= norm


@njit(cache=True, fastmath=True)
def thruster_moment_now(x, wrench, work, out):
    """The thrusters' total force and moment at the state x (f_T; n_T + n_Q + n_M, eq 2.7)."""
    for j in range(6):
        out[j] = wrench[j]
    for i in range(4):
        g = _GYRO + 4 * i
        a, b, c = gyroscopic_moment(work[g], work[g + 1], work[g + 2], work[g + 3], x[10], x[11], x[12])
        out[3] += a
        out[4] += b
        out[5] += c


@njit(cache=True, fastmath=True)
def advance(x, act, cmd, h, n_steps, winds, sc, inv_mass, j_a, positions, work, wrench_out):
    """Advance one airship by n_steps physics steps of length h under the command `cmd`.

    `winds` holds the NED wind at the n_steps + 1 step boundaries. `wrench_out` (12) receives
    the thrusters' force and moment held over the last step, then the same with the gyroscopic
    moment at the final state: [fx, fy, fz, mx, my, mz] twice.
    """
    decay = math.exp(-h / sc[P_TAU])
    wrench = wrench_out[:6]
    for s in range(n_steps):
        actuate(act, cmd, h, decay, sc, positions, wrench, work, _GYRO)
        rk4_step(x, h, wrench, winds[s], winds[s + 1], sc, inv_mass, j_a, work)
        ground_contact(x)
    thruster_moment_now(x, wrench, work, wrench_out[6:12])


@njit(cache=True, fastmath=True, parallel=True)
def advance_batch(xs, acts, cmds, h, n_steps, winds, sc, inv_mass, j_a, positions, works, wrenches):
    """`advance` for N independent airships at once (rows of xs, acts, cmds; winds is N x steps+1 x 3)."""
    for i in prange(xs.shape[0]):
        advance(xs[i], acts[i], cmds[i], h, n_steps, winds[i], sc, inv_mass, j_a, positions,
                works[i], wrenches[i])
