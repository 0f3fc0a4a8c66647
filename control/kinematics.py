"""Small numba helpers shared by the low-level controller and the guidance: angle wrapping,
body speed from the ground velocity (eq 2.1), Euler-angle rates and the first-order filter."""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True)
def wrap_angle(a: float) -> float:
    """Wrap an angle to (-pi, pi] [rad]."""
    return a - 2.0 * math.pi * math.ceil((a - math.pi) / (2.0 * math.pi))


@njit(cache=True)
def body_forward_speed(vn: float, ve: float, vd: float, pitch: float, yaw: float) -> float:
    """Forward speed u [m/s]: the first row of R_i->b (eq 2.1) applied to the NED ground velocity."""
    ct = math.cos(pitch)
    return ct * math.cos(yaw) * vn + ct * math.sin(yaw) * ve - math.sin(pitch) * vd


@njit(cache=True)
def euler_rates(roll: float, pitch: float, p: float, q: float, r: float) -> tuple[float, float, float]:
    """Z-Y-X Euler-angle rates (phi_dot, theta_dot, psi_dot) [rad/s] from the body rates.

    The kinematic inverse of eq 2.1's rotation sequence; cos(theta) is kept away from zero
    (|theta| < 89.9 deg) so the yaw rate stays finite.
    """
    sr, cr = math.sin(roll), math.cos(roll)
    ct = max(math.cos(pitch), 1.7e-3)
    yaw_part = q * sr + r * cr
    return p + yaw_part * math.sin(pitch) / ct, q * cr - r * sr, yaw_part / ct


@njit(cache=True)
def lowpass_gain(cutoff_hz: float, dt: float) -> float:
    """Blend factor of a first-order low-pass filter, y += k*(x - y), exact for a held input:
    k = 1 - exp(-2*pi*f_c*dt), so a unit step gives y_n = 1 - exp(-2*pi*f_c*n*dt)."""
    return 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * dt)
