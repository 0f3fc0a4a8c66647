"""The Mk-II ALTAV parameter set (shared/spec/mk2-parameters.md), with each value's source.

All values are SI. A `Params` is immutable; `load_params(preset, overrides)` is the one way the
rest of the project builds one, and it rejects unknown keys, wrong shapes, non-finite values and
values that leave no meaningful model (a zero mass, a negative drag coefficient, an inertia that
is not positive definite) with a `ParamError` whose message starts with the key and gives the
reason. Zero is accepted wherever physics allows it: no gravity, no drag or damping, no added
mass (case V1's ideal fluid).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

DEG = math.pi / 180.0


class ParamError(ValueError):
    """A parameter override that cannot be used; the message starts with the key."""


def _vec(*values: float) -> tuple[float, ...]:
    return tuple(float(v) for v in values)


@dataclass(frozen=True)
class Params:
    """Physical parameters of one airship and its environment (SI units)."""

    # Environment
    rho: float = 1.204  # air density, kg/m^3 (App. C)
    nu: float = 14.813e-6  # kinematic viscosity, m^2/s (App. C)
    g: float = 9.806  # gravity, m/s^2 (sec 4.2.2)
    # Mass, volume, geometry
    mass: float = 6.416  # total inertial mass incl. helium, kg (Table 2-4, CAD)
    volume: float = 4.75  # hull volume, m^3 (inferred: m22/k2 and the 0.70 kg heaviness of sec 4.2.2)
    length: float = 4.8  # hull length, m (sec 1.1.1)
    d_max: float = 1.5  # maximum diameter, m (sec 1.1.1; R(0) = 0.750 in eq 2.39)
    x_m: float = 2.210  # centre of buoyancy from the nose, m (sec 2.5.2)
    r_cg: tuple[float, ...] = _vec(0.027, 0.0, 0.10)  # CG from CB, body frame, m (x: sec 4.2.2; z: assumed)
    A_f: float = 1.770  # frontal area, m^2 (Table 2-4)
    A_p: float = 5.204  # planform area, m^2 (sec 4.2.3, Table 2-4)
    J: tuple[float, ...] = _vec(3.4, 0, 0, 0, 9.0, 0, 0, 0, 9.8)  # true inertia about CB, kg m^2 (assumed)
    # Added mass (eq 2.4-2.6)
    m11: float = 0.646  # axial added mass, kg (sec 4.2.6.1)
    m22: float = 4.672  # lateral added mass, kg (sec 4.2.6.2)
    m33: float = 2.9  # added inertia about y and z, kg m^2 (inferred: Lamb's k' = 0.48 x I_D)
    # Aerodynamics
    C_d: float = 0.67  # cross-flow drag coefficient (App. C, Table 4-4)
    eta: float = 1.0  # drag proportionality factor with C_d = 0.67 (App. B, App. C)
    C_A0: float = 0.058  # axial drag, hull + protuberances (sec 2.2.2.3)
    k_omega: float = 4.42  # rotational damping, N m/(rad/s)^2 (sec 2.2.1)
    # Thrusters and servos
    thruster_positions: tuple[float, ...] = _vec(
        1.172, 0.994, 0.0, -1.025, 0.977, 0.0, -1.025, -0.977, 0.0, 1.172, -0.994, 0.0
    )  # body frame from CB, m, thrusters 1..4 (Table 4-3)
    tau_thrust: float = 0.4  # first-order thrust lag, s (App. A, sec 4.2.6.1)
    thrust_max: float = 10.0  # N per thruster (assumed; hover needs about 1.7 N each)
    k_T: float = 1.993e-5  # thrust = k_T * omega_prop^2, N/(rad/s)^2 (eq 2.23)
    k_Q: float = 31.52e-3  # aerodynamic torque per thrust, N m/N (eq 2.33)
    I_t: float = 1.25e-4  # spinning inertia about the spin axis, kg m^2 (Table 2-3)
    I_t_transverse: float = 0.65e-4  # transverse spinning inertia, kg m^2 (sec 2.3.1; unused by eq 2.30)
    servo_max: float = 90.0 * DEG  # servo range +-, rad (sec 3.2)
    servo_rate: float = 287.0 * DEG  # servo rate limit, rad/s (sec 3.2)
    gyroscopic: float = 1.0  # 1 includes the thrusters' gyroscopic moment (eq 2.30-2.31), 0 leaves it out
    reaction_torque: float = 1.0  # 1 includes the thrusters' reaction torque (eq 2.36-2.37), 0 leaves it out

    @property
    def heaviness(self) -> float:
        """Net heaviness h_a = m - rho*V, kg (eq 4.2, sec 4.2.2)."""
        return self.mass - self.rho * self.volume

    @property
    def inertia(self) -> np.ndarray:
        return np.array(self.J, dtype=float).reshape(3, 3)

    @property
    def positions(self) -> np.ndarray:
        return np.array(self.thruster_positions, dtype=float).reshape(4, 3)


_SHAPES: dict[str, tuple[int, ...]] = {"r_cg": (3,), "J": (3, 3), "thruster_positions": (4, 3)}
_POSITIVE: dict[str, str] = {
    # A zero (or negative) value of these leaves no model to integrate: each with the reason.
    "rho": "the air's density: without air there is no buoyancy rho V and no displaced-air mass",
    "mass": "the airship's inertial mass: its weight m g and the body's inertia",
    "volume": "the hull's volume: without it there is no buoyancy and no displaced-air mass",
    "length": "a hull dimension",
    "d_max": "a hull dimension",
    "x_m": "the centre of buoyancy lies aft of the nose",
    "A_f": "a hull area (to leave out the axial drag, set C_A0 to 0)",
    "A_p": "a hull area (to leave out the cross-flow drag, set C_d or eta to 0)",
    "tau_thrust": "the thrust lag's time constant: each step's exp(-h / tau) divides by it",
    "thrust_max": "the thrusters' limit: the flight controller allocates thrust within it",
    "k_T": "the propeller speed sqrt(T / k_T) of eq 2.24 divides by it",
}
_NON_NEGATIVE: dict[str, str] = {
    # Zero is physics (V1's ideal fluid has no gravity, drag or damping); negative is not.
    "g": "gravity's magnitude, pointing down (+z in NED); 0 is no gravity",
    "nu": "a kinematic viscosity; 0 is an ideal fluid",
    "m11": "an added mass; 0 leaves it out",
    "m22": "an added mass; 0 leaves it out",
    "m33": "an added inertia; 0 leaves it out",
    "C_d": "a drag coefficient; 0 is no cross-flow drag",
    "eta": "a drag proportionality factor; 0 is no cross-flow drag",
    "C_A0": "a drag coefficient; 0 is no axial drag",
    "k_omega": "a damping coefficient; 0 is no rotational damping",
    "k_Q": "the reaction torque per thrust; 0 is none",
    "I_t": "a spinning inertia; 0 is none",
    "I_t_transverse": "a spinning inertia; 0 is none",
    "servo_max": "the servos' range +-servo_max; 0 holds the thrusters pointing up",
    "servo_rate": "the servos' rate limit; 0 holds them where they start",
}
_FLAGS = {"gyroscopic", "reaction_torque"}
SERVO_RANGE_MAX = math.pi / 2
"""The largest servo range: beyond +-90 deg a thruster would push down, which it cannot
(mk2-parameters.md), and the servo's sine and cosine polynomials are exact only up to it."""
MAX_SCALE = 100.0
"""A scalar override is at most this many times the Mk-II's value: beyond it the model is no
longer an airship like it (and a stiff one, k_omega 1e9, fails on its first step)."""

PRESETS: dict[str, dict[str, Any]] = {
    "mk2": {},
    # Table 4-1 and 4-2: flight days in the Stinger Dome.
    "flight-2012-04-12": {"mass": 6.102, "volume": 4.50},
    "flight-2012-04-15": {"mass": 6.090, "volume": 4.47},
}


def _coerce(key: str, value: Any) -> float | tuple[float, ...]:
    """Check one override against its key's shape; return the stored form."""
    if key in _SHAPES:
        shape = _SHAPES[key]
        try:
            arr = np.array(value, dtype=float)
        except (TypeError, ValueError):
            raise ParamError(f"{key}: expected numbers of shape {shape}") from None
        if key == "J" and arr.shape == (3,):
            arr = np.diag(arr)
        if arr.shape != shape:
            raise ParamError(f"{key}: expected shape {shape}, got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ParamError(f"{key}: values must be finite")
        return tuple(float(v) for v in arr.ravel())
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParamError(f"{key}: expected a number, got {type(value).__name__}")
    number = float(value)
    if not math.isfinite(number):
        raise ParamError(f"{key}: must be finite, got {value}")
    if key in _POSITIVE and number <= 0:
        raise ParamError(f"{key}: must be positive ({_POSITIVE[key]}), got {value}")
    if key in _NON_NEGATIVE and number < 0:
        raise ParamError(f"{key}: must not be negative ({_NON_NEGATIVE[key]}), got {value}")
    if key in _FLAGS and number not in (0.0, 1.0):
        raise ParamError(f"{key}: must be 0 or 1 (1 includes the term, 0 leaves it out), got {value}")
    if key == "servo_max" and number > SERVO_RANGE_MAX * (1.0 + 1e-12):
        raise ParamError(f"{key}: must be at most pi/2 = {SERVO_RANGE_MAX:.6g} rad (90 deg: a "
                         f"thruster cannot push down), got {value}")
    mk2 = getattr(Params, key)
    if mk2 > 0 and number > mk2 * MAX_SCALE:
        raise ParamError(f"{key}: {value:g} is more than {MAX_SCALE:g} times the Mk-II's {mk2:g}")
    return number


def load_params(preset: str = "mk2", overrides: Mapping[str, Any] | None = None) -> Params:
    """The named preset with `overrides` applied by key; raises ParamError naming the key."""
    if preset not in PRESETS:
        raise ParamError(f"preset: unknown preset {preset!r} (known: {', '.join(PRESETS)})")
    known = {f.name for f in dataclasses.fields(Params)}
    values: dict[str, Any] = {}
    for key, value in {**PRESETS[preset], **(overrides or {})}.items():
        if key not in known:
            raise ParamError(f"{key}: unknown parameter")
        values[key] = _coerce(key, value)
    params = Params(**values)
    _check_inertia(params, "r_cg" in values and "J" not in values)
    return params


def _check_inertia(params: Params, cg_moved: bool) -> None:
    """J must be an inertia matrix (symmetric, positive definite), and so must the inertia about
    the CG that it implies with the mass at r_cg (parallel axes): otherwise the body's kinetic
    energy, 1/2 nu^T M nu of eq 2.4, is not positive and the model is meaningless. The second
    names r_cg when only r_cg was given, else J."""
    inertia = params.inertia
    if not np.allclose(inertia, inertia.T, rtol=0.0, atol=1e-12 * float(np.abs(inertia).max())):
        raise ParamError("J: must be symmetric (an inertia matrix)")
    if np.any(np.linalg.eigvalsh(inertia) <= 0):
        raise ParamError("J: must be positive definite (an inertia matrix: every axis' moment "
                         "of inertia is positive)")
    r = np.array(params.r_cg)
    about_cg = inertia - params.mass * (float(r @ r) * np.eye(3) - np.outer(r, r))
    if np.any(np.linalg.eigvalsh(about_cg) <= 0):
        raise ParamError(f"{'r_cg' if cg_moved else 'J'}: the inertia about the CG, "
                         "J - mass (|r_cg|^2 I - r_cg r_cg^T), must be positive definite (the CG "
                         "is too far from the CB for this J and mass)")
