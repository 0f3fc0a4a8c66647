"""Monte Carlo flights: one scenario flown N times at once under randomly drawn winds.

Mode changes go through one `FlightController` per airship (the same code as a single flight);
between them, every airship's controller kernels and the plant run in one compiled loop over
the batch, with the per-run metrics accumulated as it flies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from numba import njit, prange

from control.controller import FlightController
from control.gains import GainSet
from control.guidance import guidance_step
from control.kinematics import wrap_angle
from control.layout import GS_DONE, GS_TARGET, GS_YT, GS_ZT, S_PITCH, S_ROLL, S_YAW
from control.llc import llc_step
from server.phases import apply_phase
from sim.dynamics import advance
from sim.params import load_params
from sim.plant import PHYSICS_STEP_S, AirshipBatch, measure_truth, substeps
from sim.wind import Wind
from telemetry.scenario import Scenario

CHUNK_S = 10.0
CAPTURE_M = 1.0  # a wayline counts as captured once both cross-track errors are within this

# Per-run metric columns, in order.
METRICS = ("completed", "time_s", "xtrack_max_m", "xtrack_rms_m", "energy_ns", "attitude_err_max_deg")
_DONE_T, _CAPTURED, _XT_MAX, _XT_SUM2, _XT_N, _ENERGY, _ATT_MAX, N_ACC = range(8)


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


@njit(cache=True)
def _accumulate(acc, meas, setp, cmd, gstate, waypoint_mode, t, dt):
    """Add one tick to a run's metric accumulators."""
    for i in range(4):
        acc[_ENERGY] += cmd[i] * dt
    if not waypoint_mode:
        return
    err = max(abs(meas[6] - setp[S_ROLL]), abs(meas[7] - setp[S_PITCH]),
              abs(wrap_angle(meas[8] - setp[S_YAW])))
    acc[_ATT_MAX] = max(acc[_ATT_MAX], math.degrees(err))
    done = gstate[GS_DONE] != 0.0
    if done and math.isnan(acc[_DONE_T]):
        acc[_DONE_T] = t
    if done:
        return
    yt, zt = gstate[GS_YT], gstate[GS_ZT]
    if acc[_CAPTURED] == 0.0 and gstate[GS_TARGET] >= 1 and abs(yt) < CAPTURE_M and abs(zt) < CAPTURE_M:
        acc[_CAPTURED] = 1.0
    if acc[_CAPTURED] != 0.0:
        acc[_XT_MAX] = max(acc[_XT_MAX], abs(yt))
        acc[_XT_SUM2] += yt * yt
        acc[_XT_N] += 1.0


@njit(cache=True, parallel=True)
def fly_ticks(n_ticks, t0, dt, sub, winds, xs, acts, cmds, works, wrenches, sc, inv_mass, j_a, positions,
              llc_params, llcs, setps, gcfg, gstates, waypoints, waypoint_mode, accs):
    """Fly every airship n_ticks controller ticks (guidance, LLC, plant), accumulating metrics."""
    for i in prange(xs.shape[0]):
        meas = np.empty(12)
        for k in range(n_ticks):
            measure_truth(xs[i], meas)
            if waypoint_mode:
                guidance_step(gcfg, gstates[i], waypoints, meas, dt, setps[i])
            llc_step(llc_params, llcs[i], meas, setps[i], dt, cmds[i])
            _accumulate(accs[i], meas, setps[i], cmds[i], gstates[i], waypoint_mode, t0 + k * dt, dt)
            advance(xs[i], acts[i], cmds[i], dt / sub, sub, winds[i, k * sub:(k + 1) * sub + 1],
                    sc, inv_mass, j_a, positions, works[i], wrenches[i])


def _metrics(acc: np.ndarray) -> np.ndarray:
    """Per-run metric table (runs x METRICS) from the accumulators."""
    out = np.full((acc.shape[0], len(METRICS)), np.nan)
    done = ~np.isnan(acc[:, _DONE_T])
    out[:, 0] = done
    out[:, 1] = acc[:, _DONE_T]
    seen = acc[:, _XT_N] > 0
    out[seen, 2] = acc[seen, _XT_MAX]
    out[seen, 3] = np.sqrt(acc[seen, _XT_SUM2] / acc[seen, _XT_N])
    out[:, 4] = acc[:, _ENERGY]
    out[:, 5] = acc[:, _ATT_MAX]
    return out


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
                step_s=PHYSICS_STEP_S)
    batch = AirshipBatch(params, wind, scenario.initial.given())
    controllers = [FlightController(gains, thrust_max_n=params.thrust_max, dt_s=dt) for _ in range(runs)]
    acc = np.zeros((runs, N_ACC))
    acc[:, _DONE_T] = np.nan
    total_ticks = int(math.floor(scenario.duration_s / dt + 1e-9)) + 1
    starts = [int(round(p.at_s / dt)) for p in scenario.phases] + [total_ticks]
    sub, m = substeps(dt), batch.model
    meas = np.empty(12)
    for index, phase in enumerate(scenario.phases):
        t = starts[index] * dt
        for fc in controllers:
            apply_phase(fc, phase, t)
        cmds = np.empty((runs, 8))
        for i, fc in enumerate(controllers):  # the phase's first tick: mode entry, in Python
            measure_truth(batch.x[i], meas)
            cmds[i] = fc.tick(meas, t)
        batch.advance(cmds, dt)
        states = [fc.kernel_state() for fc in controllers]
        closed = phase.mode in ("closed_loop", "waypoint")
        llcs, setps = np.stack([s.llc for s in states]), np.stack([s.setp for s in states])
        gstates = np.stack([s.gstate for s in states])
        k, end = starts[index] + 1, starts[index + 1]
        while k < end:
            n = min(end - k, int(CHUNK_S / dt))
            if closed:
                fly_ticks(n, k * dt, dt, sub, wind.block(n * sub), batch.x, batch.act, cmds, batch.work,
                          batch.wrench, m.scalars, m.inv_mass, m.j_a, m.positions, states[0].params,
                          llcs, setps, states[0].gcfg, gstates, states[0].waypoints,
                          states[0].waypoint_mode, acc)
            else:
                for _ in range(n):
                    batch.advance(cmds, dt)
                acc[:, _ENERGY] += cmds[:, :4].sum(axis=1) * dt * n
            k += n
            progress(k * dt)
        for i, s in enumerate(states):  # hand the kernel state back for the next mode change
            s.llc[:], s.setp[:], s.gstate[:], s.cmd[:] = llcs[i], setps[i], gstates[i], cmds[i]
    return _metrics(acc)
