"""Small numba helpers shared by the low-level controller and the guidance: angle wrapping,
atan2, body speed from the ground velocity (eq 2.1), Euler-angle rates and the first-order
filter."""

from __future__ import annotations

import math

from control.jit import kernel

# Cephes' atan (S. L. Moshier): a rational approximation on [0, 0.66] after reduction.
_ATAN_P = (-8.750608600031904122785e-1, -1.615753718733365076637e1, -7.500855792314704667340e1,
           -1.228866684490136173410e2, -6.485021904942025371773e1)
_ATAN_Q = (2.485846490142306297962e1, 1.650270098316988542046e2, 4.328810604912902668951e2,
           4.853903996359136964868e2, 1.945506571482613964425e2)
_PI_4_LOW = 0.5 * 6.123233995736765886130e-17  # the part of pi/4 a double does not hold


@kernel
def _atan_unit(x: float) -> float:
    """atan(x) for 0 <= x <= 1 (Cephes' reduction about 1 and its rational approximation)."""
    if x > 0.66:
        base, z, low = math.pi / 4.0, (x - 1.0) / (x + 1.0), _PI_4_LOW
    else:
        base, z, low = 0.0, x, 0.0
    p0, p1, p2, p3, p4 = _ATAN_P
    q0, q1, q2, q3, q4 = _ATAN_Q
    zz = z * z
    p = (((p0 * zz + p1) * zz + p2) * zz + p3) * zz + p4
    q = ((((zz + q0) * zz + q1) * zz + q2) * zz + q3) * zz + q4
    return base + (z + z * (zz * p / q) + low)


@kernel
def atan2(y: float, x: float) -> float:
    """atan2(y, x) [rad] within 2 ulp of libm's, about twice as fast (libm's atan2 was a quarter of
    a Monte Carlo run: the allocation and the course angles call it six times a tick). Zeros,
    infinities and NaN go to libm, so the IEEE signed-zero rules hold."""
    ax, ay = abs(x), abs(y)
    if not (ax < math.inf and ay < math.inf) or (ax == 0.0 and ay == 0.0):
        return math.atan2(y, x)
    angle = math.pi / 2.0 - _atan_unit(ax / ay) if ay > ax else _atan_unit(ay / ax)
    return math.copysign(math.pi - angle if x < 0.0 else angle, y)


@kernel
def wrap_angle(a: float) -> float:
    """Wrap an angle to (-pi, pi] [rad]."""
    if -math.pi < a <= math.pi:
        return a
    return a - 2.0 * math.pi * math.ceil((a - math.pi) / (2.0 * math.pi))


@kernel
def body_forward_speed(vn: float, ve: float, vd: float, sin_pitch: float, cos_pitch: float,
                       sin_yaw: float, cos_yaw: float) -> float:
    """Forward speed u [m/s]: the first row of R_i->b (eq 2.1), [c_theta c_psi, c_theta s_psi,
    -s_theta], applied to the NED ground velocity (sines and cosines passed in, shared)."""
    return cos_pitch * (cos_yaw * vn + sin_yaw * ve) - sin_pitch * vd


@kernel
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
