"""Counter-based random numbers: each draw is a hash of a key (the seed, the run and the stream)
and its position in that stream (splitmix64), so a run's draws depend on nothing else: not on
how many runs are drawn beside it, in which order, or in which blocks.

The streams: the sensors' noise (`sim.sensors`), the Dryden gusts' white noise (`sim.wind`) and
the wind drawn for each Monte Carlo run (`uniform_draws`).
"""

from __future__ import annotations

import math

import numpy as np

from accel.jit import njit
from accel.lanemath import sincos

GOLDEN = np.uint64(0x9E3779B97F4A7C15)  # splitmix64's increment: 2^64 / golden ratio
SENSOR_STREAM, GUST_STREAM, DRAW_STREAM = 0, 1, 2


@njit(cache=True, inline="always")
def mix(z):
    """splitmix64's finaliser: a uint64 whose every bit depends on every bit of z."""
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@njit(cache=True, inline="always")
def stream_key(seed: int, run: int, stream: int):
    """The key of run `run`'s `stream` under `seed` (the sensors' stream keeps the key it had
    before the others were added: its noise is unchanged)."""
    key = mix(np.uint64(seed) * GOLDEN + np.uint64(run) + np.uint64(7919))
    return key if stream == SENSOR_STREAM else mix(key ^ (GOLDEN * np.uint64(stream)))


@njit(cache=True, inline="always")
def uniform(key, position):
    """A uniform draw in (0, 1), number `position` of the stream `key`."""
    return (float(mix(key + GOLDEN * (np.uint64(position) + np.uint64(1))) >> np.uint64(11)) + 0.5) * 2.0 ** -53


@njit(cache=True, inline="always", error_model="numpy")
def normal_pair(key, position) -> tuple[float, float]:
    """Two independent standard normal draws, pair number `position` of the stream `key`
    (Box-Muller on the uniforms 2 position and 2 position + 1)."""
    a, b = uniform(key, 2 * position), uniform(key, 2 * position + 1)
    radius = math.sqrt(-2.0 * math.log(a))
    s, c = sincos(2.0 * math.pi * b)
    return radius * c, radius * s


@njit(cache=True, error_model="numpy")
def uniform_draws(seed: int, low, high, out) -> None:
    """Run i's Monte Carlo draws into row i of `out` (runs x k): uniform within [low, high)
    per column, from run i's own stream."""
    for i in range(out.shape[0]):
        key = stream_key(seed, i, DRAW_STREAM)
        for j in range(out.shape[1]):
            out[i, j] = low[j] + (high[j] - low[j]) * uniform(key, j)
