"""The guidance equations of sec 3.3, one numba function each (angles in rad, SI).

Used by `control.guidance.guidance_step`; each function is a pure map of scalars, branch-free
and inlined, so that the loops over airships run them on SIMD lanes.
"""

from __future__ import annotations

import math

from accel.kernels import lane_kernel
from accel.lanemath import atan2, exp
from control.kinematics import wrap_angle


@lane_kernel
def ghost_setpoints(target_n: float, target_e: float, target_d: float, n: float, e: float,
                    d: float, psi_hold: float) -> tuple[float, float, float]:
    """Ghost-vehicle guidance, eq 3.5-3.7: (psi_d, theta_d, h_d) toward the target point.

    psi_d = atan2(E_tar - E_a, N_tar - N_a) (eq 3.5); theta_d = -atan((D_tar - D_a) / horizontal
    distance) (eq 3.6); h_d = -D_tar (eq 3.7). Directly above or below the target the heading
    is undefined and `psi_hold` is returned.
    """
    dn, de, dd = target_n - n, target_e - e, target_d - d
    horizontal = math.sqrt(dn * dn + de * de)
    psi = atan2(de, dn) if horizontal > 1e-9 else psi_hold
    return psi, atan2(-dd, horizontal), -target_d


@lane_kernel
def course_angles(vn: float, ve: float, vd: float, yaw: float, pitch: float,
                  min_speed: float) -> tuple[float, float]:
    """Horizontal and vertical course angles (chi, eta) from the ground velocity, eq 3.8-3.9.

    chi = atan2(V_E, V_N), eta = atan2(-V_D, sqrt(V_N^2 + V_E^2)). Both are undefined at rest:
    below `min_speed` of horizontal ground speed chi falls back to the yaw, and below
    `min_speed` of total ground speed eta falls back to the pitch.
    """
    horizontal_sq = vn * vn + ve * ve
    min_sq = min_speed * min_speed
    chi = atan2(ve, vn) if horizontal_sq >= min_sq else yaw
    eta = atan2(-vd, math.sqrt(horizontal_sq)) if horizontal_sq + vd * vd >= min_sq else pitch
    return chi, eta


@lane_kernel
def wayline_angles(dn: float, de: float, dd: float) -> tuple[float, float, float]:
    """Heading chi_t, climb angle eta_t and length of a wayline from its NED extent (Fig 3-14)."""
    horizontal = math.hypot(dn, de)
    return atan2(de, dn), atan2(-dd, horizontal), math.hypot(horizontal, dd)


@lane_kernel
def track_rotation(chi_t: float, eta_t: float) -> tuple[float, float, float, float]:
    """The sines and cosines that make up R_i->tr of eq 3.10: (cos chi_t, sin chi_t,
    cos eta_t, sin eta_t)."""
    return math.cos(chi_t), math.sin(chi_t), math.cos(eta_t), math.sin(eta_t)


@lane_kernel
def to_track_frame(cc: float, sc: float, ce: float, se: float, vn: float, ve: float,
                   vd: float) -> tuple[float, float, float]:
    """R_i->tr of eq 3.10 (given by `track_rotation`) applied to an NED vector.

    For a position, pass r_a - W_prev: eq 3.11 as printed (R r_a - W_prev) subtracts the
    wayline's start after rotating; the track-frame position is r_t = R (r_a - W_prev).
    """
    along_horizontal = cc * vn + sc * ve
    return (ce * along_horizontal - se * vd, -sc * vn + cc * ve, se * along_horizontal + ce * vd)


@lane_kernel
def _decay(x: float, k: float) -> float:
    """exp(-k*|x|/2): the exponential of eq 3.13/3.14, evaluated where it cannot overflow
    (both laws are odd and their slopes even in x)."""
    return exp(-0.5 * k * abs(x))


@lane_kernel
def sigma(y_t: float, chi_max: float, a: float) -> float:
    """Commanded course relative to the wayline, eq 3.13:
    chi_max*(exp(-a*y/2) - 1)/(exp(-a*y/2) + 1): y_t > 0 (right of the line) commands a course
    to the left, back toward it; |sigma| -> chi_max far from the line."""
    e = _decay(y_t, a)
    return -math.copysign(chi_max * (1.0 - e) / (1.0 + e), y_t)


@lane_kernel
def sigma_slope(y_t: float, chi_max: float, a: float) -> float:
    """d sigma / d y_t, eq 3.18: -a*chi_max*exp(-a*y/2)/(exp(-a*y/2) + 1)^2."""
    e = _decay(y_t, a)
    return -a * chi_max * e / ((e + 1.0) * (e + 1.0))


@lane_kernel
def mu(z_t: float, eta_max: float, b: float) -> float:
    """Commanded climb relative to the wayline, eq 3.14:
    -eta_max*(exp(-b*z/2) - 1)/(exp(-b*z/2) + 1): z_t > 0 (below the line, z down) commands
    a climb."""
    e = _decay(z_t, b)
    return math.copysign(eta_max * (1.0 - e) / (1.0 + e), z_t)


@lane_kernel
def mu_slope(z_t: float, eta_max: float, b: float) -> float:
    """d mu / d z_t, the braces of eq 3.23: b*eta_max*exp(-b*z/2)/(exp(-b*z/2) + 1)^2."""
    e = _decay(z_t, b)
    return b * eta_max * e / ((e + 1.0) * (e + 1.0))


@lane_kernel
def yaw_setpoint_rate(y_t: float, dy_dt: float, chi_tilde: float, kp_chi: float,
                      chi_max: float, a: float) -> float:
    """psi_d rate [rad/s], eq 3.20: (d sigma/d y_t)*dy_t/dt + K_P_chi*(sigma(y_t) - chi_tilde).

    dy_t/dt is the ground velocity's Y_t component (eq 3.19 writes it V_g sin(chi~) cos(eta^)).
    """
    return (sigma_slope(y_t, chi_max, a) * dy_dt
            + kp_chi * wrap_angle(sigma(y_t, chi_max, a) - chi_tilde))


@lane_kernel
def pitch_setpoint_rate(z_t: float, dz_dt: float, eta_hat: float, kp_eta: float,
                        eta_max: float, b: float) -> float:
    """theta_d rate [rad/s], eq 3.23: (d mu/d z_t)*dz_t/dt + K_P_eta*(mu(z_t) - eta_hat).

    dz_t/dt is the ground velocity's Z_t component (the thesis writes -V_g sin(eta^)).
    """
    return mu_slope(z_t, eta_max, b) * dz_dt + kp_eta * (mu(z_t, eta_max, b) - eta_hat)


@lane_kernel
def height_setpoint_rate(h_line: float, h_line_rate: float, h_d: float, kp_h: float) -> float:
    """h_d rate [m/s], eq 3.26 with its signs fixed: K_P_h*(h_line - h_d) + dh_line/dt.

    h_line is the wayline's height at the airship's along-track position and dh_line/dt its
    rate of change as the airship moves along; eq 3.26 as printed mixes heights and downs.
    """
    return kp_h * (h_line - h_d) + h_line_rate


@lane_kernel
def rate_limited(value: float, rate: float, max_rate: float, dt: float) -> float:
    """Integrate `value` by `rate` over dt with |rate| <= max_rate (eq 3.21, 3.24 with limits)."""
    return value + min(max(rate, -max_rate), max_rate) * dt


# Turn anticipation (GuidanceConfig.turn_anticipation): the commanded forward speed shaped at the
# turns, the step the thesis names for its guidance (Ch. 5, future work: "generate desired
# velocity as a guidance output ... regulating the velocity to reduce cross-track errors at the
# turns"). The three constants were chosen by sweeping them over the Table 3-2 mission without
# wind and in the 0.83 m/s north wind, and the Monte Carlo of README.md "Turn anticipation".
SPEED_CUT_GAIN = 1.6
"""The cut per unit of sin^2(chi~/2), the course error's squared half-angle sine."""
SPEED_CUT_MAX = 0.6
"""The largest cut: through a right-angle turn u_d falls to 40 %, never to a standstill."""
SPEED_CUT_RATE = 0.16
"""How fast the cut may grow [1/s] (0.6 in about 4 s; it is released at once): cut at once, the
slowed airship drifted into the headwind-to-crosswind corner of the 0.83 m/s north wind."""


@lane_kernel
def speed_cut(cos_course_error: float) -> float:
    """The fraction of u_d that turn anticipation takes off for a ground course at chi~ to the
    wayline (given as cos chi~): min(SPEED_CUT_GAIN*sin^2(chi~/2), SPEED_CUT_MAX), that is
    u_d scaled by cos^2(chi~/2) made steeper and floored.

    Right after a switch chi~ is the turn angle, so the airship slows by the turn it has to make
    and speeds up again as its course comes round onto the new wayline. Slower, it turns
    tighter: a turn flown at the yaw-rate limit has the radius R = V/psi_dot_max, the radius
    waypoint path managers plan their turns with (Beard & McLain, Small Unmanned Aircraft, 2012,
    ch. 11), and the finless hull's side-slip through the turn, which carries it past the new
    wayline (V7's notes), shrinks with its speed. Switching early instead, by the lead distance
    R*tan(turn/2) at which that chapter's fillet leaves the old line, was tried and left out:
    in the 0.83 m/s north wind it cut the headwind-to-crosswind corner (wayline 3) inwards.
    """
    return min(SPEED_CUT_GAIN * 0.5 * (1.0 - min(max(cos_course_error, -1.0), 1.0)), SPEED_CUT_MAX)
