"""The force and moment terms of the equations of motion, eq 2.10, in the body frame.

Each term is one small function of body-frame 3-vectors passed as scalars and returned as
tuples (numba compiles them to registers; the integrator inlines them). Notation as the thesis:
v body velocity over ground, omega body rates, v_w wind in the body frame, M_a = m I + A_m,
M_Da = m_D I + A_m (eq 2.6), A_m = diag(m11, m22, m22), J_a = J + diag(0, m33, m33) (eq 2.4-2.5).
"""

from __future__ import annotations

import math

from accel.jit import FASTMATH, njit


@njit(cache=True, fastmath=FASTMATH, inline="always")
def cross(a0: float, a1: float, a2: float, b0: float, b1: float, b2: float):
    """a x b."""
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True, fastmath=FASTMATH, inline="always")
def translational_inertial_force(m, m11, m22, rx, ry, rz, u, v, w, p, q, r):
    """-omega x (M_a v) + m omega x (r_CG x omega): the inertial terms of eq 2.10's force row.

    Eq 2.3 prints +omega x (M_a v); Newton's law in the rotating body frame gives the minus
    sign (mk2-parameters.md, known slips), which makes body + added-mass kinetic energy a
    conserved quantity of the ideal-fluid motion (validation case V1).
    """
    c0, c1, c2 = cross(p, q, r, (m + m11) * u, (m + m22) * v, (m + m22) * w)
    s0, s1, s2 = cross(rx, ry, rz, p, q, r)
    d0, d1, d2 = cross(p, q, r, s0, s1, s2)
    return -c0 + m * d0, -c1 + m * d1, -c2 + m * d2


@njit(cache=True, fastmath=FASTMATH, inline="always")
def rotational_inertial_moment(m, rx, ry, rz, ja, u, v, w, p, q, r):
    """-m r_CG x (omega x v) - omega x (J_a omega): the inertial terms of eq 2.10's moment row.

    `ja` is J_a = J + A_J as a flat row-major 3x3 array.
    """
    o0, o1, o2 = cross(p, q, r, u, v, w)
    a0, a1, a2 = cross(rx, ry, rz, o0, o1, o2)
    h0 = ja[0] * p + ja[1] * q + ja[2] * r
    h1 = ja[3] * p + ja[4] * q + ja[5] * r
    h2 = ja[6] * p + ja[7] * q + ja[8] * r
    g0, g1, g2 = cross(p, q, r, h0, h1, h2)
    return -m * a0 - g0, -m * a1 - g1, -m * a2 - g2


@njit(cache=True, fastmath=FASTMATH, inline="always")
def wind_coupling_force(m_d, m11, m22, wu, wv, ww, au, av, aw, p, q, r):
    """omega x M_Da v_w - M_Da (omega x v_w) + M_Da dv_w/dt, eq 2.10 (wind/added-mass coupling).

    (wu, wv, ww) is the wind and (au, av, aw) its inertial acceleration, both in the body frame.
    """
    k1, k2 = m_d + m11, m_d + m22
    a0, a1, a2 = cross(p, q, r, k1 * wu, k2 * wv, k2 * ww)
    b0, b1, b2 = cross(p, q, r, wu, wv, ww)
    return a0 - k1 * b0 + k1 * au, a1 - k2 * b1 + k2 * av, a2 - k2 * b2 + k2 * aw


@njit(cache=True, fastmath=FASTMATH, inline="always")
def munk_moment(m_d, m11, m22, ur, vr, wr):
    """-(v - v_w) x M_Da (v - v_w), eq 2.10; equals (m22 - m11) [0, u w, -u v] (eq 4.12)."""
    c0, c1, c2 = cross(ur, vr, wr, (m_d + m11) * ur, (m_d + m22) * vr, (m_d + m22) * wr)
    return -c0, -c1, -c2


@njit(cache=True, fastmath=FASTMATH, inline="always")
def gravity_buoyancy(m, m_d, g, rx, ry, rz, gx, gy, gz):
    """f_G and n_G of eq 2.10: weight m g at the CG, buoyancy rho V g at the CB (the origin).

    (gx, gy, gz) is the unit down vector in the body frame.
    """
    heavy = (m - m_d) * g
    n0, n1, n2 = cross(rx, ry, rz, m * g * gx, m * g * gy, m * g * gz)
    return heavy * gx, heavy * gy, heavy * gz, n0, n1, n2


@njit(cache=True, fastmath=FASTMATH, inline="always")
def hull_viscous(k_n, k_a, x_p, ur, vr, wr, p, q, r):
    """Hull viscous force f_v' and moment n_v (App. B with eq 2.9's protuberance drag).

    The airspeed is taken at the planform centroid (body x = x_p); its angle of attack alpha'
    (eq B-1) enters only through the cross-flow speed |Va| sin(alpha'). The normal force
    0.5 rho |Va|^2 A_p eta C_d sin^2(alpha') opposes the cross-flow and acts at the centroid
    (eq B-2, B-5); the axial force 0.5 rho |Va|^2 A_f C_A0 cos^2(alpha') opposes the axial
    airspeed (eq B-3, B-4; C_A0 = 0.058 includes the protuberances, eq 2.18).
    `k_n` = 0.5 rho A_p eta C_d and `k_a` = 0.5 rho A_f C_A0.
    """
    vc = vr + r * x_p
    wc = wr - q * x_p
    cross_speed = math.sqrt(vc * vc + wc * wc)
    fy = -k_n * cross_speed * vc
    fz = -k_n * cross_speed * wc
    fx = -k_a * ur * abs(ur)
    return fx, fy, fz, 0.0, -x_p * fz, x_p * fy


@njit(cache=True, fastmath=FASTMATH, inline="always")
def rotational_damping(k_omega, q, r):
    """n_omega = [0, -k_omega q w_hat, -k_omega r w_hat], w_hat = sqrt(q^2 + r^2), eq 2.16: the
    damping moment M_D = k_omega w_hat^2 of eq 2.14 about the axis of (q, r)."""
    w_hat = math.sqrt(q * q + r * r)
    return 0.0, -k_omega * q * w_hat, -k_omega * r * w_hat
