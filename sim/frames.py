"""Frames and attitude: NED inertial frame, body frame, Z-Y-X Euler angles (eq 2.1).

The simulator integrates the attitude as a unit quaternion (body to NED), which has no
singularity at +-90 deg pitch (open-loop tumbles reach it) and needs no trigonometry inside
the integration step; Euler angles are produced at the edges with `quaternion_to_euler`.
"""

from __future__ import annotations

import math

import numpy as np

from accel.jit import FASTMATH, njit
from accel.lanemath import asin, atan2


def rotation_ned_to_body(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R_i->b for Z-Y-X Euler angles, eq 2.1 (a vector in NED times this gives it in the body frame)."""
    sf, cf = math.sin(roll), math.cos(roll)
    st, ct = math.sin(pitch), math.cos(pitch)
    sp, cp = math.sin(yaw), math.cos(yaw)
    return np.array([
        [ct * cp, ct * sp, -st],
        [st * sf * cp - cf * sp, st * sf * sp + cf * cp, sf * ct],
        [cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct],
    ])


@njit(cache=True, fastmath=FASTMATH, inline="always")
def euler_to_quaternion(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z), body to NED, of the Z-Y-X Euler angles of eq 2.1."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


@njit(cache=True, fastmath=FASTMATH, inline="always")
def quaternion_to_euler(q0: float, q1: float, q2: float, q3: float) -> tuple[float, float, float]:
    """Z-Y-X Euler angles (roll, pitch, yaw) in rad of a unit quaternion; yaw in (-pi, pi].
    Branch-free (accel.lanemath), so loops over airships measure them on SIMD lanes."""
    roll = atan2(2.0 * (q0 * q1 + q2 * q3), 1.0 - 2.0 * (q1 * q1 + q2 * q2))
    pitch = asin(min(1.0, max(-1.0, 2.0 * (q0 * q2 - q3 * q1))))
    yaw = atan2(2.0 * (q0 * q3 + q1 * q2), 1.0 - 2.0 * (q2 * q2 + q3 * q3))
    return roll, pitch, yaw + 2.0 * math.pi if yaw <= -math.pi else yaw


@njit(cache=True, fastmath=FASTMATH, inline="always")
def body_to_ned_matrix(q0: float, q1: float, q2: float, q3: float):
    """Rows of R_b->i (the transpose of eq 2.1's R_i->b) from a unit quaternion."""
    return (
        1.0 - 2.0 * (q2 * q2 + q3 * q3), 2.0 * (q1 * q2 - q0 * q3), 2.0 * (q1 * q3 + q0 * q2),
        2.0 * (q1 * q2 + q0 * q3), 1.0 - 2.0 * (q1 * q1 + q3 * q3), 2.0 * (q2 * q3 - q0 * q1),
        2.0 * (q1 * q3 - q0 * q2), 2.0 * (q2 * q3 + q0 * q1), 1.0 - 2.0 * (q1 * q1 + q2 * q2),
    )


@njit(cache=True, fastmath=FASTMATH, inline="always")
def quaternion_rate(q0: float, q1: float, q2: float, q3: float, p: float, q: float, r: float):
    """d/dt of the body-to-NED quaternion for body rates (p, q, r): 1/2 q x (0, omega)."""
    return (
        0.5 * (-q1 * p - q2 * q - q3 * r),
        0.5 * (q0 * p + q2 * r - q3 * q),
        0.5 * (q0 * q - q1 * r + q3 * p),
        0.5 * (q0 * r + q1 * q - q2 * p),
    )
