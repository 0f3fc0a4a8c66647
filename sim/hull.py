"""The hull profile (eq 2.39) and the geometric quantities derived from it.

The published coefficients have 3 significant figures, so the profile is usable only between its
real roots (about x = -2.22 m and +2.42 m from the CB). The parameter set keeps the published
areas and volume; these integrals are checks and give the planform centroid (App. B).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

# eq 2.39, x from the CB positive toward the nose, highest power first.
PROFILE_COEFFS = (-0.00283, 0.00245, 0.0236, -0.0161, -0.0647, 0.0465, -0.0433, -0.0804, 0.750)


def hull_radius(x: np.ndarray | float) -> np.ndarray:
    """Hull radius R(x) at body station x (m from the CB, positive toward the nose), eq 2.39."""
    return np.polyval(PROFILE_COEFFS, x)


@lru_cache(maxsize=1)
def profile_ends() -> tuple[float, float]:
    """The tail and nose stations: the real roots of eq 2.39 around the CB."""
    roots = np.roots(PROFILE_COEFFS)
    real = np.sort(roots[np.abs(roots.imag) < 1e-9].real)
    return float(real[real < 0].max()), float(real[real > 0].min())


def _integrate(f, n: int = 4001) -> float:
    tail, nose = profile_ends()
    x = np.linspace(tail, nose, n)
    return float(np.trapezoid(f(x), x))


def planform_area() -> float:
    """Planform area, integral of 2R(x) dx (about 5.23 m^2; Table 2-4 gives 5.204)."""
    return _integrate(lambda x: 2.0 * hull_radius(x))


def hull_volume() -> float:
    """Hull volume, integral of pi R(x)^2 dx (about 5.16 m^3)."""
    return _integrate(lambda x: np.pi * hull_radius(x) ** 2)


def planform_centroid_x() -> float:
    """Body-x of the planform centroid, where the hull normal force acts (App. B)."""
    return _integrate(lambda x: 2.0 * x * hull_radius(x)) / planform_area()


def damping_coefficient(rho: float, c_d: float) -> float:
    """k_omega = rho * integral |x| x^2 C_d R(x) dx with a constant C_d, eq 2.15."""
    return rho * _integrate(lambda x: np.abs(x) * x**2 * c_d * hull_radius(x))
