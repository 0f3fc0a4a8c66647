"""Wind: a steady wind plus seeded Dryden turbulence (MIL-HDBK-1797, low altitude).

Directions are meteorological: `from_deg` is where the wind blows FROM (0 = from the north,
90 = from the east, sec 4.1.4.4); the NED vector points where the air goes.
The turbulence is frozen in the air and carried past the airship by the mean wind (taken as at
least 1 m/s); its intensity setting `sigma_mps` is the rms of the horizontal gust components,
the vertical one scaled by the low-altitude ratio at the reference height. The shaping filters
step every GUST_STEP_S and the gusts are interpolated linearly between their samples: the
shortest filter time constant, L_w / V at 1.5 m/s, is about 1.7 s, so 10 Hz resolves the
spectrum, and the random draws (the cost of gusty batch flights) are 5-10 times fewer than
one per physics step.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from accel.jit import njit
from sim.noise import GUST_STREAM, normal_pair, stream_key

FT = 0.3048
MIN_ADVECTION_MPS = 1.0
GUST_STEP_S = 0.1


def dryden_scales(height_m: float) -> tuple[float, float, float]:
    """Low-altitude Dryden scale lengths L_u = 2 L_v and L_w (m) and the ratio sigma_w/sigma_u."""
    h_ft = max(height_m / FT, 10.0)
    base = 0.177 + 0.000823 * h_ft
    l_u = h_ft / base**1.2 * FT
    return l_u, 0.5 * h_ft * FT, base**0.4


@njit(cache=True, nogil=True, error_model="numpy")
def gust_samples(state, seed, first, drawn, a, gains, axes, out):
    """Step each airship's three shaping filters once per sample of `out` (m x 3 x N) and write
    the gust samples, turned from the gust axes into NED, there. Airship i is run first + i of `seed`;
    its white noise for sample number drawn + k is the pairs 2 (drawn + k) and 2 (drawn + k) + 1
    of its gust stream (`sim.noise`).

    Component 0 is first order (Dryden u); components 1, 2 are the second-order Dryden
    v and w forms H = K (1 + sqrt(3) tau s) / (1 + tau s)^2 as two first-order stages.
    """
    root3 = math.sqrt(3.0)
    for i in range(out.shape[2]):
        key = stream_key(seed, first + i, GUST_STREAM)
        for k in range(out.shape[0]):
            n0, n1 = normal_pair(key, 2 * (drawn + k))
            noise = (n0, n1, normal_pair(key, 2 * (drawn + k) + 1)[0])
            state[i, 0] = a[i, 0] * state[i, 0] + (1.0 - a[i, 0]) * noise[0]
            g0 = gains[i, 0] * state[i, 0]
            g = (g0, 0.0, 0.0)
            for c in range(1, 3):
                s1 = state[i, 2 * c - 1]
                state[i, 2 * c] = a[i, c] * state[i, 2 * c] + (1.0 - a[i, c]) * s1
                state[i, 2 * c - 1] = a[i, c] * s1 + (1.0 - a[i, c]) * noise[c]
                s1, s2 = state[i, 2 * c - 1], state[i, 2 * c]
                if c == 1:
                    g = (g0, gains[i, c] * (s2 + root3 * (s1 - s2)), 0.0)
                else:
                    g = (g[0], g[1], gains[i, c] * (s2 + root3 * (s1 - s2)))
            for j in range(3):
                out[k, j, i] = g[0] * axes[i, 0, j] + g[1] * axes[i, 1, j] + g[2] * axes[i, 2, j]


class WindBlock(NamedTuple):
    """The wind over the next physics steps, as `wind_at` reads it: at step boundary b (0 = now),
    `mean` (3 x N, NED) plus the gusts interpolated linearly between their samples `gusts`
    (m x 3 x N; gusts[0] lies `phase` steps before boundary 0, one every `every` steps; m = 0
    without gusts)."""

    mean: np.ndarray
    gusts: np.ndarray
    phase: int
    every: int


@njit(cache=True, nogil=True)
def wind_at(mean, gusts, phase, every, b, out):
    """The NED wind of every airship (3 x N) at step boundary b of a `WindBlock` into `out`."""
    if gusts.shape[0] == 0:
        out[:, :] = mean
        return
    o = phase + b
    j, f = o // every, (o % every) / every
    k = min(j + 1, gusts.shape[0] - 1)
    for c in range(3):
        for i in range(out.shape[1]):
            out[c, i] = mean[c, i] + (gusts[j, c, i] + f * (gusts[k, c, i] - gusts[j, c, i]))


def _unit_gain_std(a: np.ndarray, second_order: bool) -> np.ndarray:
    """Stationary std of the shaping filters above (gain 1) under unit white noise."""
    b = 1.0 - a
    p11 = b * b / (1.0 - a * a)
    if not second_order:
        return np.sqrt(p11)
    p12 = a * b * p11 / (1.0 - a * a)
    p22 = (2.0 * a * b * p12 + b * b * p11) / (1.0 - a * a)
    c1, c2 = math.sqrt(3.0), 1.0 - math.sqrt(3.0)
    return np.sqrt(c1 * c1 * p11 + 2.0 * c1 * c2 * p12 + c2 * c2 * p22)


class Wind:
    """Steady wind plus optional Dryden gusts for N airships, handed to the plant a block of
    physics steps at a time (`block`: the mean and the gust samples, interpolated at each step
    boundary by `wind_at`, so no per-step wind array is made).

    `speed_mps`, `from_deg` and `sigma_mps` are numbers or length-N arrays. The airships are
    runs first .. first + n - 1 of `seed`: a Monte Carlo chunk of runs gets each run's own gusts.
    """

    def __init__(self, speed_mps=0.0, from_deg=0.0, sigma_mps=0.0, *, n: int = 1, seed: int = 0,
                 first: int = 0, height_m: float = 5.0, step_s: float = 0.01) -> None:
        self.n, self.step_s, self.height_m, self.seed, self.first = n, step_s, height_m, seed, first
        self.every = max(1, round(GUST_STEP_S / step_s))  # physics steps per filter step
        self.drawn = 0  # gust samples drawn so far, per airship
        self.state = np.zeros((n, 5))
        self.no_gusts = np.zeros((0, 3, n))
        self.set(speed_mps, from_deg, sigma_mps)
        # The last two gust samples (the one at or before now, the next) and the steps since the first.
        self.samples, self.phase = np.zeros((2, 3, n)), 0
        if self.gusty:
            self._draw(self.samples[1:])

    def set(self, speed_mps, from_deg, sigma_mps) -> None:
        """Change the steady wind and the gust intensity (the gust state carries on)."""
        speed = np.broadcast_to(np.asarray(speed_mps, dtype=float), (self.n,))
        to = np.radians(np.broadcast_to(np.asarray(from_deg, dtype=float), (self.n,))) + math.pi
        self.sigma = np.broadcast_to(np.asarray(sigma_mps, dtype=float), (self.n,)).copy()
        cos, sin, zero = np.cos(to), np.sin(to), np.zeros(self.n)
        self.mean = np.stack([speed * cos, speed * sin, zero])  # NED, 3 x N
        # Gust axes in NED per airship, rows: along the mean wind, across it, down.
        self.axes = np.stack([np.stack([cos, sin, zero], 1), np.stack([-sin, cos, zero], 1),
                              np.tile([0.0, 0.0, 1.0], (self.n, 1))], axis=1)
        l_u, l_w, ratio = dryden_scales(self.height_m)
        advect = np.maximum(speed, MIN_ADVECTION_MPS)
        taus = np.stack([l_u / advect, 0.5 * l_u / advect, l_w / advect], axis=1)
        self.a = np.exp(-self.step_s * self.every / taus)
        stds = np.stack([_unit_gain_std(self.a[:, 0], False), _unit_gain_std(self.a[:, 1], True),
                         _unit_gain_std(self.a[:, 2], True)], axis=1)
        self.gains = self.sigma[:, None] * np.array([1.0, 1.0, ratio]) / stds
        self.gusty = bool(np.any(self.sigma > 0.0))

    def _draw(self, out: np.ndarray) -> None:
        """The next len(out) gust samples of the shaping filters into `out` (m x 3 x N). Each
        airship's white noise is counter-based, its own, so its gusts do not depend on how
        many airships fly beside it or on how the flight is cut into blocks."""
        gust_samples(self.state, self.seed, self.first, self.drawn, self.a, self.gains, self.axes, out)
        self.drawn += out.shape[0]

    def block(self, n_steps: int) -> WindBlock:
        """The wind over the next n_steps physics steps (boundaries 0..n_steps)."""
        if not self.gusty:
            return WindBlock(self.mean, self.no_gusts, 0, self.every)
        end = self.phase + n_steps
        samples = np.empty((end // self.every + 2, 3, self.n))
        samples[:2] = self.samples
        self._draw(samples[2:])
        block = WindBlock(self.mean, samples, self.phase, self.every)
        last = end // self.every
        self.samples, self.phase = samples[last:last + 2].copy(), end % self.every
        return block

    def now(self) -> np.ndarray:
        """The NED wind of every airship now (3 x N)."""
        out = np.empty((3, self.n))
        wind_at(self.mean, self.samples if self.gusty else self.no_gusts, self.phase, self.every, 0, out)
        return out
