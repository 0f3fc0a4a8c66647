"""Small numba helpers shared by the low-level controller and the guidance: angle wrapping,
body speed from the ground velocity (eq 2.1), Euler-angle rates and the first-order
filter."""

from __future__ import annotations

import math

from accel.kernels import kernel, lane_kernel


@lane_kernel
def wrap_angle(a: float) -> float:
    """Wrap an angle to (-pi, pi] [rad]."""
    if -math.pi < a <= math.pi:
        return a
    return a - 2.0 * math.pi * math.ceil((a - math.pi) / (2.0 * math.pi))


@lane_kernel
def body_forward_speed(vn: float, ve: float, vd: float, sin_pitch: float, cos_pitch: float,
                       sin_yaw: float, cos_yaw: float) -> float:
    """Forward speed u [m/s]: the first row of R_i->b (eq 2.1), [c_theta c_psi, c_theta s_psi,
    -s_theta], applied to the NED ground velocity (sines and cosines passed in, shared)."""
    return cos_pitch * (cos_yaw * vn + sin_yaw * ve) - sin_pitch * vd


@lane_kernel
def euler_rates(sin_roll: float, cos_roll: float, sin_pitch: float, cos_pitch: float, p: float,
                q: float, r: float) -> tuple[float, float, float]:
    """Z-Y-X Euler-angle rates (phi_dot, theta_dot, psi_dot) [rad/s] from the body rates.

    The kinematic inverse of eq 2.1's rotation sequence; cos(theta) is kept away from zero
    (|theta| < 89.9 deg) so the yaw rate stays finite.
    """
    ct = max(cos_pitch, 1.7e-3)
    yaw_part = q * sin_roll + r * cos_roll
    return p + yaw_part * sin_pitch / ct, q * cos_roll - r * sin_roll, yaw_part / ct


@kernel
def lowpass_gain(cutoff_hz: float, dt: float) -> float:
    """Blend factor of a first-order low-pass filter, y += k*(x - y), exact for a held input:
    k = 1 - exp(-2*pi*f_c*dt), so a unit step gives y_n = 1 - exp(-2*pi*f_c*n*dt)."""
    return 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * dt)
