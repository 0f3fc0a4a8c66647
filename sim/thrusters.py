"""The four vectored thrusters: lag, servo, force, reaction torque and gyroscopic moment.

Thruster i sits at r_i (body frame); its servo angle alpha_i turns the thrust in the body x-z
plane: alpha = 0 pushes straight up, +90 deg pushes forward, and it can never push down.
All four propellers spin counter-clockwise seen from above (sec 2.1.1).
"""

from __future__ import annotations

import math

from accel.jit import FASTMATH, njit


@njit(cache=True, fastmath=FASTMATH, inline="always")
def thrust_lag(thrust: float, command: float, decay: float) -> float:
    """First-order thrust response T/T_cmd = 1/(tau s + 1) (eq A-1 with unit gain and the constant
    tau of mk2-parameters.md), exact over one step.

    `decay` = exp(-h / tau) for the step length h.
    """
    return command + (thrust - command) * decay


@njit(cache=True, fastmath=FASTMATH, inline="always")
def servo_step(alpha: float, command: float, alpha_max: float, rate_max: float, h: float) -> float:
    """Servo angle after one step: command limited to +-alpha_max, slew limited to rate_max (sec 3.2)."""
    target = min(alpha_max, max(-alpha_max, command))
    step = min(rate_max * h, max(-rate_max * h, target - alpha))
    return alpha + step


@njit(cache=True, fastmath=FASTMATH, inline="always")
def propeller_speed(thrust: float, per_root_thrust: float) -> float:
    """omega_prop = sqrt(T / k_T) = 224 sqrt(T) rad/s, eq 2.23-2.24, with `per_root_thrust`
    = 1 / sqrt(k_T) (no division: the loops over airships run on SIMD lanes)."""
    return per_root_thrust * math.sqrt(max(thrust, 0.0))


# Taylor coefficients of sin and cos: on the servo range |alpha| <= pi/2 these polynomials are
# exact to double precision (the first omitted terms are below 3e-16).
_SIN = tuple((-1) ** k / math.factorial(2 * k + 1) for k in range(10))
_COS = tuple((-1) ** k / math.factorial(2 * k) for k in range(11))


@njit(cache=True, fastmath=FASTMATH, inline="always")
def servo_cos_sin(alpha: float) -> tuple[float, float]:
    """(cos, sin) of a servo angle within +-pi/2, by polynomials: unlike libm calls they run on
    SIMD lanes in the loops over airships."""
    a2 = alpha * alpha
    s = _SIN[9]
    for k in range(8, -1, -1):
        s = s * a2 + _SIN[k]
    c = _COS[10]
    for k in range(9, -1, -1):
        c = c * a2 + _COS[k]
    return c, alpha * s


@njit(cache=True, fastmath=FASTMATH, inline="always")
def thruster_force(thrust: float, c: float, s: float):
    """Body-frame force T [sin(alpha), 0, -cos(alpha)]: the x_t axis of eq 2.2 ((c, s) = cos, sin of alpha)."""
    return thrust * s, 0.0, -thrust * c


@njit(cache=True, fastmath=FASTMATH, inline="always")
def reaction_torque(thrust: float, omega_prop_rate: float, k_q: float, i_t: float) -> float:
    """Q = k_Q T + I_t d(omega_prop)/dt, eq 2.36 (aerodynamic eq 2.33 plus inertial eq 2.34)."""
    return k_q * thrust + i_t * omega_prop_rate


@njit(cache=True, fastmath=FASTMATH, inline="always")
def reaction_torque_body(torque: float, c: float, s: float):
    """(R_t->b)_i [-Q, 0, 0]: one thruster's reaction torque in the body frame, eq 2.37.

    (c, s) = cos, sin of the servo angle. At alpha = 0 it is [0, 0, +Q]: it yaws the airship
    clockwise seen from above.
    """
    return -torque * s, 0.0, torque * c


@njit(cache=True, fastmath=FASTMATH, inline="always")
def gyroscopic_moment(spin_momentum: float, c: float, s: float, alpha_rate: float,
                      p: float, q: float, r: float):
    """One thruster's gyroscopic moment in the body frame, eq 2.30.

    `spin_momentum` = I_t omega_prop, (c, s) = (cos, sin) of the servo angle; the alpha_rate
    terms are the servo-rotation part. The sum over the thrusters is n_M, eq 2.31.
    """
    return (
        spin_momentum * (q * c - alpha_rate * c),
        -spin_momentum * (p * c + r * s),
        spin_momentum * (q * s - alpha_rate * s),
    )
