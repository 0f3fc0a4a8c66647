"""Monte Carlo flights: one scenario flown N times at once under randomly drawn winds.

Mode changes go through one `FlightController` per airship (the same code as a single flight);
between them, the controller kernels and the plant of each group of airships run in one
compiled loop (`fly_group`, one thread per group), with the per-run metrics accumulated as
they fly.
"""

from __future__ import annotations

import math
import sys
import threading
import time
from concurrent.futures import Future, ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from control.controller import ControllerState, FlightController
from control.gains import GainSet
from flight.compiled import (
    A_ATT_MAX,
    A_DONE_T,
    A_ENERGY,
    A_XT_MAX,
    A_XT_N,
    A_XT_SUM2,
    CHUNK_S,
    KERNEL_MODES,
    N_ACC,
    NO_HISTORY,
    NO_LOG_ROWS,
    NO_WRENCH,
    Drive,
    FlightLog,
    fly_group,
)
from flight.modes import apply_phase
from flight.outputs import Outputs
from sim.dynamics import MIDPOINT, PlantState
from sim.noise import uniform_draws
from sim.params import load_params
from sim.plant import AirshipBatch, measure_truth, substeps
from sim.sensors import Sensors
from sim.wind import Wind, WindBlock
from telemetry.scenario import Phase, Scenario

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
        """Each run's draws from its own stream: run i's wind does not depend on `runs`."""
        draws = np.empty((runs, 3))
        low, high = (np.array(bound, dtype=float) for bound in zip(speed, from_deg, gust))
        uniform_draws(seed, low, high, draws)
        return cls(*draws.T.copy())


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


class _Blocks:
    """The wind blocks of a flight's chunks, shared by the groups of airships that fly them, one
    thread each. The first group to take block j makes block j + 1 before it flies on, so the
    group ahead does the work while the other catches up (a thread of its own for it would
    take its time from one core, and leave the other core waiting at the end). Blocks are made
    in order, and dropped once every group has taken them."""

    def __init__(self, make: Callable[[int], WindBlock], sizes: list[int], readers: int) -> None:
        self._make, self._sizes = make, sizes
        self._left = [readers] * len(sizes)
        self._made: dict[int, Future] = {}
        self._claimed = 0  # blocks 0 .. _claimed - 1 are made, or being made by a group
        self._lock = threading.Lock()

    def take(self, j: int) -> WindBlock:
        """Block j; made here if no group has made it yet, and block j + 1 then made too."""
        with self._lock:
            todo = [(k, Future()) for k in range(self._claimed, min(j + 1, len(self._sizes) - 1) + 1)]
            self._made.update(todo)
            self._claimed += len(todo)
            wanted, self._left[j] = self._made[j], self._left[j] - 1
            if not self._left[j]:
                del self._made[j]
        for k, future in todo:
            if k > j:
                wanted.result()  # the wind is made in order: block j first
            try:
                future.set_result(self._make(self._sizes[k]))
            except BaseException as exc:
                future.set_exception(exc)  # the other groups fail with it rather than wait
                raise
        return wanted.result()


def _measure(sensors: Sensors, x: np.ndarray, t: float) -> np.ndarray:
    """What the controllers of a group of airships see at time t (one airship per row), `x`
    their plant states (one per column)."""
    truth = np.empty((x.shape[1], 12))
    for i in range(x.shape[1]):
        measure_truth(np.ascontiguousarray(x[:, i]), truth[i])
    return np.ascontiguousarray(sensors.measure_columns(t, truth.T).T)


def _group_state(states: list[ControllerState]) -> ControllerState:
    """A group's controllers as the compiled flight reads them: the per-airship arrays stacked
    one airship per row, the shared ones (LLC parameters, guidance settings, waypoints) the
    first's; no frozen-mode history (Monte Carlo flies no frozen phase)."""
    first = states[0]

    def stacked(name: str) -> np.ndarray:
        return np.stack([getattr(s, name) for s in states])

    return ControllerState(first.params, stacked("llc"), stacked("setp"), first.gcfg, stacked("gstate"),
                           first.waypoints, stacked("cmd"), stacked("held"), *NO_HISTORY)


def _enter_mode(controllers: list[FlightController], phase: Phase, t: float, meas: np.ndarray) -> bool:
    """Enter `phase` at time t through each airship's controller (`meas`: what each sees, one
    per row); the phase's ticks, the entry tick included, then run compiled, all airships
    alike. Whether the LLC engages on the entry tick is returned."""
    engage = False
    for i, fc in enumerate(controllers):
        apply_phase(fc, phase, t)
        engage = fc.begin_external_tick(meas[i], t)
    return engage


def fly_montecarlo(scenario: Scenario, draws: WindDraws,
                   progress: Callable[[float], None] = lambda seconds: None) -> np.ndarray:
    """Fly `scenario` once per draw; the per-run metrics (runs x METRICS).

    Supports the idle, manual, closed_loop and waypoint phases, and every sensor model: the
    airships' sensor noise, like their gusts, is their own (run i of the scenario's seed).
    `progress` is called with the simulated seconds that every airship has flown.
    The airships fly in independent groups of columns, one thread each (`AirshipBatch.threads`,
    one per core), each from phase to phase at its own pace: one group's mode entries (Python)
    overlap the other's flight (compiled, without the GIL), and no group waits for the other
    at the chunks' ends.
    """
    if any(p.mode == "frozen" for p in scenario.phases):
        raise ValueError("montecarlo flies idle, manual, closed_loop and waypoint phases, not frozen")
    runs, dt = len(draws.speed_mps), scenario.dt_s
    params = load_params(scenario.preset, scenario.params)
    gains = GainSet.preset().updated(scenario.gain_updates())
    wind = Wind(draws.speed_mps, draws.from_deg, draws.gust_sigma_mps, n=runs, seed=scenario.seed,
                step_s=dt / substeps(dt, MONTECARLO_STEP_S))
    batch = AirshipBatch(params, wind, scenario.initial.given(), order=MONTECARLO_ORDER)
    # no frozen phases, so no command history to keep (a 60 s one per airship costs 0.1 s per 1,000)
    controllers = [FlightController(gains, thrust_max_n=params.thrust_max, dt_s=dt, history_s=dt)
                   for _ in range(runs)]
    acc = np.zeros((runs, N_ACC))
    acc[:, A_DONE_T] = np.nan
    total_ticks = int(math.floor(scenario.duration_s / dt + 1e-9)) + 1
    starts = [int(round(p.at_s / dt)) for p in scenario.phases] + [total_ticks]
    per = int(CHUNK_S / dt)
    # each phase with its first and end ticks and its chunks (first tick, ticks), one wind block each
    plan = [(phase, start, end, [(k, min(end - k, per)) for k in range(start, end, per)])
            for phase, start, end in zip(scenario.phases, starts, starts[1:])]
    sub = substeps(dt, batch.step_s)
    groups = [(g * runs // batch.threads, (g + 1) * runs // batch.threads) for g in range(batch.threads)]
    flown, lock, stop = [0.0] * len(groups), threading.Lock(), threading.Event()

    def fly(g: int, lo: int, hi: int, blocks: _Blocks) -> None:
        cols, fcs, j = slice(lo, hi), controllers[lo:hi], 0
        log = FlightLog(acc[cols], NO_LOG_ROWS)
        sensors = Sensors(scenario.sensors, scenario.seed, lo, hi - lo)
        for phase, start, end, chunks in plan:
            engage = _enter_mode(fcs, phase, start * dt, _measure(sensors, batch.X[:, cols], start * dt))
            states = [fc.kernel_state() for fc in fcs]
            ctl = _group_state(states)
            for k, n in chunks:
                if stop.is_set():
                    return
                block, j = blocks.take(j), j + 1
                wind_cols = WindBlock(np.ascontiguousarray(block.mean[:, cols]),
                                      np.ascontiguousarray(block.gusts[:, :, cols]), block.phase, block.every)
                plant = PlantState(np.ascontiguousarray(batch.X[:, cols]), np.ascontiguousarray(batch.A[:, cols]),
                                   NO_WRENCH)
                drive = Drive(n, k * dt, dt, sub, batch.order, KERNEL_MODES[phase.mode], engage and k == start)
                fly_group(drive, wind_cols, plant, batch.model, sensors.record(), ctl, log)
                batch.X[:, cols], batch.A[:, cols] = plant.x, plant.act
                with lock:
                    flown[g] = (k + n) * dt
                    progress(min(flown))
            for fc, s, i in zip(fcs, states, range(hi - lo)):  # the kernel state back
                s.llc[:], s.setp[:], s.gstate[:], s.cmd[:] = ctl.llc[i], ctl.setp[i], ctl.gstate[i], ctl.cmd[i]
                fc.ticked_externally((end - 1) * dt)

    sizes = [n * sub for *_, chunks in plan for _, n in chunks]
    blocks = _Blocks(wind.block, sizes, len(groups))
    with ThreadPoolExecutor(len(groups)) as pool:
        flying = [pool.submit(fly, g, lo, hi, blocks) for g, (lo, hi) in enumerate(groups)]
        try:
            for done in as_completed(flying):
                done.result()
        finally:
            stop.set()  # on an error or an interrupt the other groups stop at their next chunk
    return _metrics(acc)


def montecarlo(scenario: Scenario, runs: int, seed: int, speed: tuple[float, float] | None,
               from_deg: tuple[float, float] | None, gust: tuple[float, float] | None,
               csv: Path | None, quiet: bool) -> None:
    """`airship-gs montecarlo`: fly `scenario` `runs` times in winds drawn from the given ranges
    (None: the scenario's montecarlo range, else its wind), write the per-run metrics as CSV
    (all or none) and print a summary. A path that cannot be written raises UsageError, a
    scenario Monte Carlo cannot fly ValueError, before anything is written."""
    with Outputs(csv) as outputs:
        wind, ranges = scenario.wind, scenario.montecarlo
        sigma = wind.gust.sigma_mps if wind.gust else 0.0
        speed = speed or ranges.wind_speed_mps or (wind.speed_mps, wind.speed_mps)
        from_deg = from_deg or ranges.wind_from_deg or (wind.from_deg, wind.from_deg)
        gust = gust or ranges.gust_sigma_mps or (sigma, sigma)
        draws = WindDraws.uniform(runs, seed, speed, from_deg, gust)
        bar = None

        def progress(seconds: float) -> None:  # the bar shows once the airships fly
            nonlocal bar
            if bar is None and not quiet:
                from tqdm import tqdm
                bar = tqdm(total=round(scenario.duration_s), unit="sim-s", file=sys.stderr, leave=False)
            if bar is not None:
                bar.update(round(seconds) - bar.n)

        start = time.perf_counter()
        try:
            metrics = fly_montecarlo(scenario, draws, progress)
        finally:
            if bar is not None:
                bar.close()  # the bar's line cleared, on an interrupt too
        wall = time.perf_counter() - start
        table = np.column_stack([np.arange(runs), draws.speed_mps, draws.from_deg, draws.gust_sigma_mps,
                                 metrics])
        header = ("run", "wind_speed_mps", "wind_from_deg", "gust_sigma_mps", *METRICS)
        if csv is not None:
            np.savetxt(outputs[csv], table, delimiter=",", header=",".join(header), comments="", fmt="%.10g")
        outputs.commit()
    done = metrics[:, 0] == 1
    print(f"{runs} runs of {scenario.duration_s:g} s in {wall:.2f} s "
          f"({runs * scenario.duration_s / wall:,.0f} airship-seconds per second)")
    print(f"mission completed: {done.sum()} of {runs}")
    for j, name in enumerate(METRICS[1:], start=1):
        col = metrics[:, j][~np.isnan(metrics[:, j])]
        if col.size:
            print(f"  {name:22s} mean {col.mean():9.3f}   p95 {np.percentile(col, 95):9.3f}   max {col.max():9.3f}")
