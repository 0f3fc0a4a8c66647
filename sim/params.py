"""The Mk-II ALTAV parameter set (shared/spec/mk2-parameters.md), with each value's source.

All values are SI. A `Params` is immutable; `load_params(preset, overrides)` is the one way the
rest of the project builds one, and it rejects unknown keys, wrong shapes and non-finite values
with a `ParamError` whose message starts with the key.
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
_POSITIVE = {"rho", "g", "mass", "volume", "length", "d_max", "A_f", "A_p", "tau_thrust",
             "thrust_max", "k_T", "servo_max", "servo_rate", "x_m"}
_FLAGS = {"gyroscopic", "reaction_torque"}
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
        raise ParamError(f"{key}: must be positive, got {value}")
    if key in _FLAGS and number not in (0.0, 1.0):
        raise ParamError(f"{key}: must be 0 or 1, got {value}")
    if number < 0 and key not in _FLAGS:
        raise ParamError(f"{key}: must not be negative, got {value}")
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
    if np.any(np.linalg.eigvalsh(params.inertia + params.inertia.T) <= 0):
        raise ParamError("J: the inertia matrix must be symmetric positive definite")
    return params
