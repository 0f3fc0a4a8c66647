"""Monte Carlo flights: one scenario flown N times at once under randomly drawn winds.

Mode changes go through one `FlightController` per airship (the same code as a single flight);
between them, the controller kernels and the plant of each group of airships run in one
compiled loop (`fly_group`, one thread per group), with the per-run metrics accumulated as
they fly. `fly_montecarlo` flies any chunk of runs (run i's flight is its own): all of them in
this process, or chunks of them as the tasks of a dask cluster (`fly_sets`, `flight.cluster`),
for one gain set or several over the same winds (`flight.study`).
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

from accel.jit import native_kernels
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

    def __len__(self) -> int:
        return len(self.speed_mps)

    def runs(self, lo: int, hi: int) -> WindDraws:
        """The draws of runs lo .. hi - 1."""
        return WindDraws(self.speed_mps[lo:hi].copy(), self.from_deg[lo:hi].copy(), self.gust_sigma_mps[lo:hi].copy())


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


def scenario_gains(scenario: Scenario) -> GainSet:
    """The gains a scenario flies: Table 3-1's re-tuned set with the scenario's overrides."""
    return GainSet.preset().updated(scenario.gain_updates())


def check_phases(scenario: Scenario) -> None:
    """ValueError if `scenario` has a phase Monte Carlo does not fly (frozen)."""
    if any(p.mode == "frozen" for p in scenario.phases):
        raise ValueError("montecarlo flies idle, manual, closed_loop and waypoint phases, not frozen")


def fly_montecarlo(scenario: Scenario, draws: WindDraws,
                   progress: Callable[[float], None] = lambda seconds: None, *,
                   gains: GainSet | None = None, first: int = 0, threads: int | None = None) -> np.ndarray:
    """Fly runs first .. first + len(draws) - 1 of `scenario`, one per draw, with `gains` (None:
    the scenario's); the per-run metrics (runs x METRICS).

    This is the one Monte Carlo flight: the threaded command flies all runs in one call, each
    task of a cluster (`flight.cluster`) a chunk of them. Run i's flight is its own whatever
    the chunk it flies in: its wind draw, gusts and sensor noise are run i of the scenario's
    seed. Supports the idle, manual, closed_loop and waypoint phases, and every sensor model.
    `progress` is called with the simulated seconds that every airship has flown.
    The airships fly in independent groups of columns, one thread each (`threads`, default one
    per core), each from phase to phase at its own pace: one group's mode entries (Python)
    overlap the other's flight (compiled, without the GIL), and no group waits for the other
    at the chunks' ends.
    """
    check_phases(scenario)
    runs, dt = len(draws), scenario.dt_s
    params = load_params(scenario.preset, scenario.params)
    gains = gains or scenario_gains(scenario)
    wind = Wind(draws.speed_mps, draws.from_deg, draws.gust_sigma_mps, n=runs, seed=scenario.seed,
                first=first, step_s=dt / substeps(dt, MONTECARLO_STEP_S))
    batch = AirshipBatch(params, wind, scenario.initial.given(), threads=threads, order=MONTECARLO_ORDER)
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
        sensors = Sensors(scenario.sensors, scenario.seed, first + lo, hi - lo)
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


@dataclass(frozen=True)
class GainSetFlight:
    """A scenario flown with a gain set (LLC gains and filters; guidance settings in the scenario)."""

    name: str
    scenario: Scenario
    gains: GainSet


CHUNK_RUNS = 250  # runs per cluster task: one compiled batch each, seconds of work


def chunk_bounds(runs: int, size: int) -> list[tuple[int, int]]:
    """Runs 0 .. runs - 1 cut into chunks (lo, hi) of `size` runs (the last may be shorter)."""
    return [(lo, min(lo + size, runs)) for lo in range(0, runs, size)]


def wind_draws(scenario: Scenario, runs: int, seed: int, speed: tuple[float, float] | None,
               from_deg: tuple[float, float] | None, gust: tuple[float, float] | None) -> WindDraws:
    """Each run's wind from the given ranges (None: the scenario's montecarlo range, else its wind)."""
    wind, ranges = scenario.wind, scenario.montecarlo
    sigma = wind.gust.sigma_mps if wind.gust else 0.0
    return WindDraws.uniform(runs, seed, speed or ranges.wind_speed_mps or (wind.speed_mps, wind.speed_mps),
                             from_deg or ranges.wind_from_deg or (wind.from_deg, wind.from_deg),
                             gust or ranges.gust_sigma_mps or (sigma, sigma))


class Progress:
    """A progress bar on stderr (tqdm), shown from the first update, none when `quiet`; cleared
    at the end of the `with` block, on an interrupt too."""

    def __init__(self, total: int, unit: str, quiet: bool) -> None:
        self.total, self.unit, self.quiet, self._bar = total, unit, quiet, None

    def to(self, n: float) -> None:
        """Show `n` of the total done."""
        if self._bar is None and not self.quiet:
            from tqdm import tqdm
            self._bar = tqdm(total=self.total, unit=self.unit, file=sys.stderr, leave=False)
        if self._bar is not None:
            self._bar.update(round(n) - self._bar.n)

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *_) -> None:
        if self._bar is not None:
            self._bar.close()


def fly_sets(sets: list[GainSetFlight], draws: WindDraws, cluster: str | None = None,
             chunk_runs: int = CHUNK_RUNS, quiet: bool = True) -> list[np.ndarray]:
    """Fly each gain set over the same draws; its per-run metrics (runs x METRICS) each.

    Without `cluster`, here: one set after the other, each in one `fly_montecarlo` call (one
    thread per core), the bar in simulated seconds. With one (`flight.cluster.connect`), in
    chunks of `chunk_runs` runs, each a `fly_montecarlo` call of one thread on a worker, the bar
    in runs: run i's metrics are those of the call here, bit for bit."""
    runs = len(draws)
    if cluster is None:
        duration = round(sets[0].scenario.duration_s)
        with Progress(duration * len(sets), "sim-s", quiet) as bar:
            return [fly_montecarlo(s.scenario, draws, lambda seconds, k=k: bar.to(k * duration + seconds),
                                   gains=s.gains) for k, s in enumerate(sets)]
    from flight.cluster import connect, run_chunks

    for s in sets:
        check_phases(s.scenario)  # here, before a cluster starts
    if not native_kernels():  # numba's cache written once, here, before the workers read it
        fly_montecarlo(sets[0].scenario, draws.runs(0, 1), gains=sets[0].gains, threads=1)
    out = [np.full((runs, len(METRICS)), np.nan) for _ in sets]
    chunks = [((k, lo, hi), (s.scenario, draws.runs(lo, hi)), {"gains": s.gains, "first": lo, "threads": 1})
              for k, s in enumerate(sets) for lo, hi in chunk_bounds(runs, chunk_runs)]
    with Progress(runs * len(sets), "runs", quiet) as bar, connect(cluster) as client:
        flown = 0

        def done(key: tuple[int, int, int], metrics: np.ndarray) -> None:
            nonlocal flown
            k, lo, hi = key
            out[k][lo:hi] = metrics
            flown += hi - lo
            bar.to(flown)

        run_chunks(client, fly_montecarlo, chunks, done)
    return out


def print_summary(metrics: np.ndarray) -> None:
    """The completed runs and each metric's mean, 95th percentile and maximum."""
    print(f"mission completed: {int((metrics[:, 0] == 1).sum())} of {len(metrics)}")
    for j, name in enumerate(METRICS[1:], start=1):
        col = metrics[:, j][~np.isnan(metrics[:, j])]
        if col.size:
            print(f"  {name:22s} mean {col.mean():9.3f}   p95 {np.percentile(col, 95):9.3f}   max {col.max():9.3f}")


def montecarlo(scenario: Scenario, draws: WindDraws, csv: Path | None, quiet: bool,
               cluster: str | None = None, chunk_runs: int = CHUNK_RUNS) -> None:
    """`airship-gs montecarlo`: fly `scenario` once per draw, here or on `cluster` (`fly_sets`),
    write the per-run metrics as CSV (all or none) and print a summary. A path that cannot be
    written or a cluster that cannot be reached raises UsageError, a scenario Monte Carlo cannot
    fly ValueError, before anything is written."""
    runs = len(draws)
    with Outputs(csv) as outputs:
        start = time.perf_counter()
        metrics, = fly_sets([GainSetFlight("", scenario, scenario_gains(scenario))], draws, cluster,
                            chunk_runs, quiet)
        wall = time.perf_counter() - start
        table = np.column_stack([np.arange(runs), draws.speed_mps, draws.from_deg, draws.gust_sigma_mps,
                                 metrics])
        header = ("run", "wind_speed_mps", "wind_from_deg", "gust_sigma_mps", *METRICS)
        if csv is not None:
            np.savetxt(outputs[csv], table, delimiter=",", header=",".join(header), comments="", fmt="%.10g")
        outputs.commit()
    print(f"{runs} runs of {scenario.duration_s:g} s in {wall:.2f} s "
          f"({runs * scenario.duration_s / wall:,.0f} airship-seconds per second)")
    print_summary(metrics)
