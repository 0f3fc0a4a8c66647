"""Monte Carlo on dask.distributed (flight.cluster): chunks of runs give run i's metrics bit for
bit as the threaded flight does, on a LocalCluster of real worker processes, through a worker
killed mid-study; an unreachable scheduler and Ctrl-C stop the command with nothing written."""

import json
import logging
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from accel.jit import native_kernels
from flight.montecarlo import GainSetFlight, WindDraws, fly_montecarlo, fly_sets, scenario_gains
from flight.study import study
from telemetry.scenario import parse_scenario
from tests.waiting import wait_until

SHORT = {
    "name": "short square", "duration_s": 70, "seed": 2, "sensors": "sgps",
    "initial": {"height_m": 0.0},
    "phases": [
        {"at_s": 0, "mode": "closed_loop", "setpoints": {"roll_deg": 0, "pitch_deg": 0, "yaw_deg": 0,
                                                         "u_mps": 0, "height_m": 4}},
        {"at_s": 10, "mode": "waypoint", "waypoints": [[0, 0, -4], [0, 15, -4], [15, 15, -4]]},
    ],
}


def draws(runs: int, seed: int = 6) -> WindDraws:
    return WindDraws.uniform(runs, seed, (0.0, 1.0), (0.0, 360.0), (0.0, 0.3))


def test_a_chunk_of_runs_flies_each_run_as_the_whole_batch_does():
    """Runs lo..hi flown on their own (run offset `first`: their own gusts and sensor noise) are
    those runs of the whole batch, bit for bit, in one thread or in groups; a chunk flown as
    runs 0.. instead gets other gusts and noise."""
    scenario, wind = parse_scenario(SHORT), draws(9)
    whole = fly_montecarlo(scenario, wind)
    chunks = [fly_montecarlo(scenario, wind.runs(lo, hi), first=lo, threads=1) for lo, hi in ((0, 4), (4, 9))]
    assert np.all(whole[:, 0] == 1)
    assert np.array_equal(np.concatenate(chunks), whole, equal_nan=True)
    unshifted = fly_montecarlo(scenario, wind.runs(4, 9), threads=1)
    assert not np.array_equal(unshifted, whole[4:9], equal_nan=True)


def run_cli(tmp_path, *args, timeout=180):
    path = tmp_path / "s.json"
    path.write_text(json.dumps(SHORT))
    return subprocess.run([sys.executable, "-m", "cli.main", "montecarlo", str(path), *args],
                          capture_output=True, text=True, timeout=timeout)


def test_montecarlo_on_a_local_cluster_writes_the_threaded_csv(tmp_path):
    """`--cluster local:2` in chunks of 4 runs: the CSV is the threaded command's, byte for byte."""
    common = ("--runs", "10", "--seed", "3", "--wind-speed", "0:1", "--gust", "0:0.3", "--wind-from", "0:360")
    threaded, cluster = tmp_path / "threaded.csv", tmp_path / "cluster.csv"
    proc = run_cli(tmp_path, *common, "--csv", str(threaded), "--quiet")
    assert proc.returncode == 0, proc.stderr
    proc = run_cli(tmp_path, *common, "--csv", str(cluster), "--cluster", "local:2", "--chunk-runs", "4")
    assert proc.returncode == 0, proc.stderr
    assert "mission completed: 10 of 10" in proc.stdout
    assert re.search(r"/10 \[.*runs/s", proc.stderr)  # the bar counts the runs of completed chunks
    assert cluster.read_text() == threaded.read_text()


def closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_unreachable_scheduler_is_one_line_and_exit_2(tmp_path):
    out = tmp_path / "mc.csv"
    start = time.monotonic()
    proc = run_cli(tmp_path, "--runs", "3", "--csv", str(out), "--cluster", f"tcp://127.0.0.1:{closed_port()}")
    assert time.monotonic() - start < 30
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert "no scheduler answers" in proc.stderr and not out.exists() and list(tmp_path.iterdir()) == [tmp_path / "s.json"]
    proc = run_cli(tmp_path, "--runs", "3", "--cluster", "remote")
    assert proc.returncode == 2 and "--cluster: expected local, local:WORKERS or tcp://HOST:PORT" in proc.stderr


def test_a_scenario_montecarlo_cannot_fly_is_refused_before_a_cluster_starts(tmp_path):
    path = tmp_path / "frozen.json"
    path.write_text(json.dumps({**SHORT, "phases": [*SHORT["phases"], {"at_s": 20, "mode": "frozen", "average_s": 5}]}))
    proc = subprocess.run([sys.executable, "-m", "cli.main", "montecarlo", str(path), "--runs", "3", "--cluster",
                           "local:2"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and proc.stderr.strip().splitlines() == [
        "airship-gs montecarlo: montecarlo flies idle, manual, closed_loop and waypoint phases, not frozen"]


def test_ctrl_c_on_the_cluster_cancels_the_chunks_and_writes_nothing(tmp_path):
    """Ctrl-C once chunks have completed, to the command's process group as a terminal sends it:
    exit 130 with one line after the bar (the workers leave Ctrl-C to the command), no CSV and
    no temporary left beside it."""
    path, out = tmp_path / "s.json", tmp_path / "mc.csv"
    path.write_text(json.dumps({**SHORT, "duration_s": 400}))
    proc = subprocess.Popen([sys.executable, "-m", "cli.main", "montecarlo", str(path), "--runs", "4000",
                             "--cluster", "local:2", "--chunk-runs", "20", "--csv", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    seen, deadline = b"", time.monotonic() + 120
    while not re.search(rb"\b[1-9][0-9]*/4000", seen) and time.monotonic() < deadline:  # a chunk done
        byte = proc.stderr.read(1)
        if not byte:
            break
        seen += byte
    assert re.search(rb"\b[1-9][0-9]*/4000", seen), seen
    os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C: to the command and its workers
    err = proc.communicate(timeout=60)[1].decode()
    assert proc.returncode == 130 and "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert err.split("\r")[-1].strip() == "airship-gs montecarlo: interrupted"
    assert list(tmp_path.iterdir()) == [path]


@pytest.fixture
def cluster():
    """A LocalCluster of two worker processes, one thread each, on 127.0.0.1."""
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None, silence_logs=logging.ERROR) as local, Client(local) as client:
        yield local, client


def test_a_worker_killed_mid_study_has_its_chunks_flown_again(cluster, tmp_path):
    """A study of two gain sets in 8 chunks on the cluster's scheduler; once the first chunk is
    done, the process of a worker flying one is killed: its chunks fly again elsewhere, and the
    CSV holds every (gain set, run) once, as the threaded study writes it. The workers fly on
    the kernels built ahead of time (no numba imported) when the build is current."""
    local, client = cluster
    from control.gains import GainSet

    scenario = parse_scenario({**SHORT, "sensors": "ideal"})
    flights = [GainSetFlight("Table 3-1", scenario, scenario_gains(scenario)),
               GainSetFlight("as in [8]", scenario, GainSet.preset("as_in_8"))]
    wind = draws(800)  # chunks of 200 runs: a chunk is half a second of a worker's time or more
    threaded, on_cluster = tmp_path / "threaded.csv", tmp_path / "cluster.csv"
    study(flights, wind, threaded, None, None, quiet=True)
    killed = []

    def chunks_done() -> int:
        return client.run_on_scheduler(lambda dask_scheduler: sum(
            ts.state == "memory" and str(ts.key).startswith("fly_montecarlo") for ts in dask_scheduler.tasks.values()))

    def kill_a_busy_worker() -> None:  # the study runs in the main thread (its outputs' commit needs it)
        wait_until(chunks_done, 120, "a first chunk flown")
        busy = wait_until(lambda: [w for w, keys in client.processing().items() if keys], 60, "a worker flying")
        pid = client.run(os.getpid)[busy[0]]
        os.kill(pid, signal.SIGKILL)
        killed.append(pid)

    killer = threading.Thread(target=kill_a_busy_worker, daemon=True)
    killer.start()
    study(flights, wind, on_cluster, None, None, quiet=True, cluster=local.scheduler_address, chunk_runs=200)
    killer.join(timeout=10)
    assert killed and killed[0] not in client.run(os.getpid).values()
    lines = on_cluster.read_text().splitlines()
    keys = [tuple(line.split(",")[:2]) for line in lines[1:]]
    assert len(keys) == 1600 and len(set(keys)) == 1600
    assert on_cluster.read_text() == threaded.read_text()
    loaded = client.run(lambda: "numba" in sys.modules)
    assert not native_kernels() or not any(loaded.values()), loaded


def test_the_gain_sets_of_a_cluster_study_are_those_flown_here(cluster):
    """fly_sets on a cluster returns, per gain set, the threaded metrics bit for bit, with one
    run per chunk and with chunks longer than the runs."""
    local, _ = cluster
    scenario = parse_scenario(SHORT)
    sets = [GainSetFlight("a", scenario, scenario_gains(scenario)),
            GainSetFlight("b", scenario, scenario_gains(scenario).updated({"height": {"P": 1.2}}))]
    wind = draws(5, seed=11)
    here = fly_sets(sets, wind)
    assert not np.array_equal(here[0], here[1], equal_nan=True)
    for chunk_runs in (1, 8):
        there = fly_sets(sets, wind, local.scheduler_address, chunk_runs)
        assert all(np.array_equal(a, b, equal_nan=True) for a, b in zip(here, there))
