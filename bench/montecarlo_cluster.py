"""Monte Carlo on Dask against threads: the Table 3-2 mission, N runs (10,000 by default) in
drawn winds, in this process.

Prints:
  - the threaded flight (`airship-gs montecarlo` without --cluster: one thread per core) and the
    same runs on a LocalCluster of W worker processes (`--cluster local:W`, one thread each, in
    chunks of CHUNK_RUNS runs), in airship-seconds per wall second, and their ratio; the
    cluster's figure is from the first chunk submitted to the last result, its workers started
    and warm (the start is printed apart), and its metrics are checked to be the threaded ones;
    and the CPU time each took (this process's, and the workers' processes'), a ratio that
    holds on a machine busy with other work too;
  - the scheduler's measured cost: the round trip of one empty task, and the time per task of a
    burst of empty tasks (the scheduler's and the workers' share of each task);
  - from those, an estimate for 100 workers: the chunk size below which the scheduler's cost per
    task is as long as the workers' time between tasks (it dominates), and the one that keeps it
    under 5 %.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from accel.jit import native_kernels
from flight.cluster import connect
from flight.montecarlo import CHUNK_RUNS, GainSetFlight, WindDraws, fly_montecarlo, fly_sets, scenario_gains
from flight.scenario_run import read_scenario

MISSION = Path(__file__).resolve().parent.parent / "scenarios" / "table-3-2-north-wind.json"
EMPTY_TASKS = 2000
ROUND_TRIPS = 200
WORKERS_ESTIMATE = 100


def nothing(i: int) -> int:
    return i


def scheduler_costs(client) -> tuple[float, float]:
    """(round trip of one empty task, time per task of a burst of EMPTY_TASKS empty tasks), s."""
    client.submit(nothing, -1, pure=False).result()
    start = time.perf_counter()
    for i in range(ROUND_TRIPS):
        client.submit(nothing, i, pure=False).result()
    round_trip = (time.perf_counter() - start) / ROUND_TRIPS
    start = time.perf_counter()
    client.gather(client.map(nothing, range(EMPTY_TASKS), pure=False))
    return round_trip, (time.perf_counter() - start) / EMPTY_TASKS


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=10_000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--chunk-runs", type=int, default=CHUNK_RUNS)
    args = parser.parse_args()
    scenario = read_scenario(str(MISSION))
    flight = GainSetFlight("Table 3-1", scenario, scenario_gains(scenario))
    draws = WindDraws.uniform(args.runs, 1, (0.0, 1.5), (0.0, 360.0), (0.0, 0.3))
    work = args.runs * scenario.duration_s
    fly_montecarlo(scenario, draws.runs(0, 2))  # kernels loaded (or compiled) before the clock starts

    start, cpu = time.perf_counter(), time.process_time()
    threaded, = fly_sets([flight], draws)
    threaded_s, threaded_cpu = time.perf_counter() - start, time.process_time() - cpu

    start = time.perf_counter()
    with connect(f"local:{args.workers}") as client:
        client.wait_for_workers(args.workers)
        client.run(lambda: fly_montecarlo(scenario, draws.runs(0, 2), threads=1))  # each worker warm
        started_s = time.perf_counter() - start
        start, cpu, workers_cpu = time.perf_counter(), time.process_time(), client.run(time.process_time)
        clustered, = fly_sets([flight], draws, client.scheduler.address, args.chunk_runs)
        cluster_s = time.perf_counter() - start
        cluster_cpu = time.process_time() - cpu + sum(t - workers_cpu[w] for w, t in client.run(time.process_time).items())
        round_trip, per_task = scheduler_costs(client)

    same = np.array_equal(threaded, clustered, equal_nan=True)
    native = "ahead-of-time kernels" if native_kernels() else "numba JIT (no current build: make)"
    print(f"{scenario.name}: {args.runs} runs of {scenario.duration_s:g} s, {native}")
    print(f"threaded (one thread per core):     {work / threaded_s:9,.0f} airship-seconds per second ({threaded_s:.1f} s)")
    print(f"--cluster local:{args.workers}, {args.chunk_runs} runs a chunk: {work / cluster_s:9,.0f} airship-seconds "
          f"per second ({cluster_s:.1f} s; starting the cluster and warming its workers: {started_s:.1f} s more)")
    print(f"  ratio cluster / threaded: {threaded_s / cluster_s:.2f}; metrics bit for bit the threaded ones: {same}")
    print(f"  CPU time, this process and the workers (the ratio where other work shares the cores): threaded "
          f"{threaded_cpu:.1f} s, cluster {cluster_cpu:.1f} s, ratio {threaded_cpu / cluster_cpu:.2f}")
    print(f"scheduler: empty task round trip {round_trip * 1e3:.2f} ms; per task in a burst of {EMPTY_TASKS} "
          f"{per_task * 1e3:.2f} ms")
    per_run_s = args.workers * cluster_s / args.runs  # a worker's time per run, the cluster's overheads in it
    chunk_s = args.chunk_runs * per_run_s
    dominates = WORKERS_ESTIMATE * per_task / per_run_s  # runs per chunk: workers' time between tasks = per_task
    print(f"estimate for {WORKERS_ESTIMATE} workers: a chunk of {args.chunk_runs} runs is {chunk_s:.2f} s of a "
          f"worker; the scheduler, at {per_task * 1e3:.2f} ms a task, hands out a task every {chunk_s / WORKERS_ESTIMATE * 1e3:.1f} ms "
          f"({per_task * WORKERS_ESTIMATE / chunk_s:.0%} busy)")
    print(f"  it dominates below {dominates:.0f} runs a chunk; under 5 % of its capacity from {20 * dominates:.0f} runs "
          f"a chunk; {args.runs} runs on {WORKERS_ESTIMATE} workers need chunks of at most "
          f"{args.runs // WORKERS_ESTIMATE} runs to keep every worker busy")


if __name__ == "__main__":
    main()
