"""Wind: a steady wind plus seeded Dryden turbulence (MIL-HDBK-1797, low altitude).

Directions are meteorological: `from_deg` is where the wind blows FROM (0 = from the north,
90 = from the east, sec 4.1.4.4); the NED vector points where the air goes.
The turbulence is frozen in the air and carried past the airship by the mean wind (taken as at
least 1 m/s); its intensity setting `sigma_mps` is the rms of the horizontal gust components,
the vertical one scaled by the low-altitude ratio at the reference height.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

FT = 0.3048
MIN_ADVECTION_MPS = 1.0


def steady_wind_ned(speed_mps: float, from_deg: float) -> np.ndarray:
    """NED velocity of a wind of `speed_mps` blowing from `from_deg`."""
    to = math.radians(from_deg) + math.pi
    return np.array([speed_mps * math.cos(to), speed_mps * math.sin(to), 0.0])


def dryden_scales(height_m: float) -> tuple[float, float, float]:
    """Low-altitude Dryden scale lengths L_u = 2 L_v and L_w (m) and the ratio sigma_w/sigma_u."""
    h_ft = max(height_m / FT, 10.0)
    base = 0.177 + 0.000823 * h_ft
    l_u = h_ft / base**1.2 * FT
    return l_u, 0.5 * h_ft * FT, base**0.4


@njit(cache=True)
def _filter_block(state, noise, a, gains, out):
    """Run the three shaping filters over `noise` (n x 3), writing the gusts (n x 3) to `out`.

    Component 0 is first order (Dryden u); components 1, 2 are the second-order Dryden
    v and w forms H = K (1 + sqrt(3) tau s) / (1 + tau s)^2 as two first-order stages.
    """
    root3 = math.sqrt(3.0)
    for k in range(noise.shape[0]):
        state[0] = a[0] * state[0] + (1.0 - a[0]) * noise[k, 0]
        out[k, 0] = gains[0] * state[0]
        for c in range(1, 3):
            s1, s2 = state[2 * c - 1], state[2 * c]
            state[2 * c] = a[c] * s2 + (1.0 - a[c]) * s1
            state[2 * c - 1] = a[c] * s1 + (1.0 - a[c]) * noise[k, c]
            out[k, c] = gains[c] * (state[2 * c] + root3 * (s1 - s2))


def _stationary_std_second_order(a: float) -> float:
    """Stationary std of y = x2 + sqrt(3)(x1 - x2) for the two-stage filter with unit white input."""
    f = np.array([[a, 0.0], [1.0 - a, a]])
    b = np.array([[1.0 - a], [0.0]])
    cov = np.zeros((2, 2))
    for _ in range(20000):
        nxt = f @ cov @ f.T + b @ b.T
        if np.allclose(nxt, cov, rtol=1e-12, atol=1e-15):
            break
        cov = nxt
    c = np.array([math.sqrt(3.0), 1.0 - math.sqrt(3.0)])
    return float(math.sqrt(c @ cov @ c))


class Wind:
    """Steady wind plus optional Dryden gusts, sampled at the physics step boundaries."""

    def __init__(self, speed_mps: float = 0.0, from_deg: float = 0.0, sigma_mps: float = 0.0,
                 seed: int = 0, height_m: float = 5.0, step_s: float = 0.01) -> None:
        self.step_s = step_s
        self.rng = np.random.default_rng(seed)
        self.state = np.zeros(5)
        self.set(speed_mps, from_deg, sigma_mps, height_m)
        self.current = self.mean.copy()

    def set(self, speed_mps: float, from_deg: float, sigma_mps: float, height_m: float = 5.0) -> None:
        """Change the steady wind and the gust intensity (the gust state carries on)."""
        self.mean = steady_wind_ned(speed_mps, from_deg)
        self.sigma = sigma_mps
        heading = math.radians(from_deg) + math.pi
        self.axes = np.array([[math.cos(heading), math.sin(heading), 0.0],
                              [-math.sin(heading), math.cos(heading), 0.0],
                              [0.0, 0.0, 1.0]])  # rows: along, across, down (gust axes in NED)
        l_u, l_w, ratio = dryden_scales(height_m)
        advect = max(speed_mps, MIN_ADVECTION_MPS)
        taus = np.array([l_u / advect, 0.5 * l_u / advect, l_w / advect])
        self.a = np.exp(-self.step_s / taus)
        stds = np.array([math.sqrt((1 - self.a[0]) / (1 + self.a[0])),
                         _stationary_std_second_order(self.a[1]),
                         _stationary_std_second_order(self.a[2])])
        self.gains = sigma_mps * np.array([1.0, 1.0, ratio]) / stds

    def block(self, n_steps: int) -> np.ndarray:
        """NED wind at the n_steps + 1 boundaries of the next n_steps physics steps."""
        out = np.empty((n_steps + 1, 3))
        out[0] = self.current
        if self.sigma > 0.0:
            gusts = np.empty((n_steps, 3))
            _filter_block(self.state, self.rng.standard_normal((n_steps, 3)), self.a, self.gains, gusts)
            out[1:] = self.mean + gusts @ self.axes
        else:
            out[1:] = self.mean
        self.current = out[-1].copy()
        return out
