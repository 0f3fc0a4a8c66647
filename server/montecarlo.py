"""Monte Carlo flights: one scenario flown N times at once under randomly drawn winds.

Mode changes go through one `FlightController` per airship (the same code as a single flight);
between them, every airship's controller kernels and the plant run in one compiled loop over
the batch, with the per-run metrics accumulated as it flies.
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Callable, Iterator

import numpy as np

from control.controller import FlightController
from control.gains import GainSet
from server.compiled_flight import (
    CHUNK_S, N_ACC, A_DONE_T, A_ENERGY, A_XT_MAX, A_XT_N, A_XT_SUM2, A_ATT_MAX, fly_ticks,
)
from server.phases import apply_phase
from sim.dynamics import MIDPOINT
from sim.params import load_params
from sim.plant import AirshipBatch, measure_truth, substeps
from sim.wind import Wind
from telemetry.scenario import Scenario

# The physics step of Monte Carlo flights, one per 50 Hz tick, and its integrator: the explicit
# midpoint method, two derivatives a step where RK4 takes four. At this step the thrust and
# servo angle held over it dominate the error, not the integrator's order. Against RK4 at 5 ms,
# the Table 3-2 mission's track moves by at most 1.4 cm and its attitude by 0.5 deg with either
# integrator (RK4 at 10 ms, the step of `simulate`: 0.2 cm and 0.03 deg). Over 1,000 gusty runs
# of it the metrics moved alike too (95th percentiles: maximum cross-track 3.2 cm, RMS 1.6 cm,
# energy 2.6 N s, maximum attitude error 0.38 deg). A tick takes a quarter of the derivatives
# of RK4 at 10 ms.
MONTECARLO_STEP_S = 0.02
MONTECARLO_ORDER = MIDPOINT

# Per-run metric columns, in order.
METRICS = ("completed", "time_s", "xtrack_max_m", "xtrack_rms_m", "energy_ns", "attitude_err_max_deg")


@dataclass(frozen=True)
class WindDraws:
    """Per-run wind: steady speed [m/s], from-direction [deg], gust intensity [m/s]."""

    speed_mps: np.ndarray
    from_deg: np.ndarray
    gust_sigma_mps: np.ndarray

    @classmethod
    def uniform(cls, runs: int, seed: int, speed: tuple[float, float], from_deg: tuple[float, float],
                gust: tuple[float, float]) -> WindDraws:
        rng = np.random.default_rng(seed)
        return cls(rng.uniform(*speed, runs), rng.uniform(*from_deg, runs), rng.uniform(*gust, runs))


def _metrics(acc: np.ndarray) -> np.ndarray:
    """Per-run metric table (runs x METRICS) from the accumulators."""
    out = np.full((acc.shape[0], len(METRICS)), np.nan)
    done = ~np.isnan(acc[:, A_DONE_T])
    out[:, 0] = done
    out[:, 1] = acc[:, A_DONE_T]
    seen = acc[:, A_XT_N] > 0
    out[seen, 2] = acc[seen, A_XT_MAX]
    out[seen, 3] = np.sqrt(acc[seen, A_XT_SUM2] / acc[seen, A_XT_N])
    out[:, 4] = acc[:, A_ENERGY]
    out[:, 5] = acc[:, A_ATT_MAX]
    return out


def _prefetched(pool: ThreadPoolExecutor, make: Callable[[int], np.ndarray],
                sizes: list[int]) -> Iterator[np.ndarray]:
    """make(size) for each of `sizes` in turn, each made in `pool` while the one before is used;
    the first is started at once."""
    pending = pool.submit(make, sizes[0])

    def made() -> Iterator[np.ndarray]:
        nonlocal pending
        for size in sizes[1:]:
            done = pending.result()
            pending = pool.submit(make, size)
            yield done
        yield pending.result()
    return made()


def fly_montecarlo(scenario: Scenario, draws: WindDraws,
                   progress: Callable[[float], None] = lambda seconds: None) -> np.ndarray:
    """Fly `scenario` once per draw; the per-run metrics (runs x METRICS).

    Supports the idle, manual, closed_loop and waypoint phases with ideal sensors.
    `progress` is called with the simulated seconds flown so far.
    """
    bad = [p.mode for p in scenario.phases if p.mode == "frozen"]
    if bad or scenario.sensors != "ideal":
        raise ValueError("montecarlo flies idle, manual, closed_loop and waypoint phases with ideal sensors")
    runs, dt = len(draws.speed_mps), scenario.dt_s
    params = load_params(scenario.preset, scenario.params)
    gains = GainSet.preset().updated({k: g.model_dump(exclude_none=True) for k, g in scenario.gains.items()})
    wind = Wind(draws.speed_mps, draws.from_deg, draws.gust_sigma_mps, n=runs, seed=scenario.seed,
                step_s=min(dt, MONTECARLO_STEP_S))
    batch = AirshipBatch(params, wind, scenario.initial.given(), order=MONTECARLO_ORDER)
    # no frozen phases, so no command history to keep (a 60 s one per airship costs 0.1 s per 1,000)
    controllers = [FlightController(gains, thrust_max_n=params.thrust_max, dt_s=dt, history_s=dt)
                   for _ in range(runs)]
    acc = np.zeros((runs, N_ACC))
    acc[:, A_DONE_T] = np.nan
    total_ticks = int(math.floor(scenario.duration_s / dt + 1e-9)) + 1
    starts = [int(round(p.at_s / dt)) for p in scenario.phases] + [total_ticks]
    sub, m = substeps(dt, batch.step_s), batch.model
    meas = np.empty(12)
    with ThreadPoolExecutor(1) as pool:  # makes the next chunk's wind while the airships fly this one
        for index, phase in enumerate(scenario.phases):
            start, end = starts[index], starts[index + 1]
            closed = phase.mode in ("closed_loop", "waypoint")
            per = int(CHUNK_S / dt)
            chunks = [(k, min(end - k, per)) for k in range(start, end, per)]
            # the phase's first wind is made while its mode is entered
            sizes = [n * sub for _, n in chunks]
            blocks = _prefetched(pool, wind.block, sizes) if closed and sizes else None
            cmds, engage = np.empty((runs, 8)), False
            for i, fc in enumerate(controllers):  # mode entry through each airship's controller
                apply_phase(fc, phase, start * dt)
                measure_truth(np.ascontiguousarray(batch.X[:, i]), meas)
                if closed:  # the entry tick's kernels run compiled, below; all airships alike
                    engage = fc.begin_external_tick(meas, start * dt)
                    cmds[i] = fc.kernel_state().cmd  # the previous command, for the LLC's engage
                else:
                    cmds[i] = fc.tick(meas, start * dt)
            states = [fc.kernel_state() for fc in controllers]
            llcs, setps = np.stack([s.llc for s in states]), np.stack([s.setp for s in states])
            gstates = np.stack([s.gstate for s in states])
            for k, n in chunks:
                if closed:
                    fly_ticks(batch.threads, n, k * dt, dt, sub, batch.order, next(blocks), batch.X, batch.A,
                              cmds, m.scalars, m.inv_mass, m.j_a, m.positions,
                              states[0].params, llcs, setps, states[0].gcfg, gstates, states[0].waypoints,
                              states[0].waypoint_mode, engage and k == start, acc)
                else:
                    for _ in range(n):
                        batch.advance(cmds, dt)
                    acc[:, A_ENERGY] += cmds[:, :4].sum(axis=1) * dt * n
                progress((k + n) * dt)
            for i, (fc, s) in enumerate(zip(controllers, states)):  # hand the kernel state back
                s.llc[:], s.setp[:], s.gstate[:], s.cmd[:] = llcs[i], setps[i], gstates[i], cmds[i]
                fc.ticked_externally((end - 1) * dt)
    return _metrics(acc)
