"""`airship-gs montecarlo`: N flights of one scenario under drawn winds, with per-run metrics."""

import json
import re
import signal
import subprocess
import sys
import time

import numpy as np

from tests.scenarios import SHORT_SQUARE


def montecarlo(tmp_path, *args, scenario=SHORT_SQUARE):
    path = tmp_path / "s.json"
    path.write_text(json.dumps(scenario))
    return subprocess.run([sys.executable, "-m", "cli.main", "montecarlo", str(path), *args],
                          capture_output=True, text=True, timeout=300)


def test_runs_write_one_metric_row_each_and_calm_runs_complete(tmp_path):
    out = tmp_path / "mc.csv"
    proc = montecarlo(tmp_path, "--runs", "6", "--seed", "5", "--wind-speed", "0:0.6", "--wind-from", "0:360",
                      "--gust", "0:0.2", "--csv", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert "mission completed: 6 of 6" in proc.stdout
    header = out.read_text().splitlines()[0].split(",")
    assert header[:4] == ["run", "wind_speed_mps", "wind_from_deg", "gust_sigma_mps"]
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    assert table.shape == (6, 10)
    col = {name: table[:, i] for i, name in enumerate(header)}
    assert np.all((col["wind_speed_mps"] >= 0) & (col["wind_speed_mps"] <= 0.6))
    assert np.all(col["completed"] == 1)
    assert np.all((col["time_s"] > 30) & (col["time_s"] < 70))
    assert np.all(col["xtrack_rms_m"] <= col["xtrack_max_m"])
    assert np.all(col["xtrack_max_m"] < 15.0)
    # Energy: about the hover thrust (6.9 N) for the whole flight, a little more to fly.
    assert np.all((col["energy_ns"] > 6.0 * 60) & (col["energy_ns"] < 12.0 * 70))


def test_same_seed_same_draws_and_metrics(tmp_path):
    a, b = (tmp_path / "a.csv"), (tmp_path / "b.csv")
    for out in (a, b):
        assert montecarlo(tmp_path, "--runs", "3", "--seed", "9", "--wind-speed", "0:1",
                          "--csv", str(out), "--quiet").returncode == 0
    assert a.read_text() == b.read_text()


def test_the_scenario_holds_the_ranges_and_the_command_overrides_them(tmp_path):
    ranged = {**SHORT_SQUARE, "duration_s": 12,
              "montecarlo": {"wind_speed_mps": [0.2, 0.4], "wind_from_deg": [90, 180]}}
    out = tmp_path / "mc.csv"
    assert montecarlo(tmp_path, "--runs", "8", "--csv", str(out), "--quiet", scenario=ranged).returncode == 0
    speed, from_deg, gust = np.loadtxt(out, delimiter=",", skiprows=1)[:, 1:4].T
    assert np.all((speed >= 0.2) & (speed <= 0.4)) and np.ptp(speed) > 0
    assert np.all((from_deg >= 90) & (from_deg <= 180)) and np.all(gust == 0)  # no gust range: the wind's
    assert montecarlo(tmp_path, "--runs", "8", "--wind-speed", "1:1", "--csv", str(out), "--quiet",
                      scenario=ranged).returncode == 0
    speed, from_deg = np.loadtxt(out, delimiter=",", skiprows=1)[:, 1:3].T
    assert np.all(speed == 1.0) and np.all((from_deg >= 90) & (from_deg <= 180))
    bad = {**ranged, "montecarlo": {"wind_speed_mps": [0.4, 0.2]}}
    proc = montecarlo(tmp_path, "--runs", "2", scenario=bad)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1
    assert "montecarlo.wind_speed_mps" in proc.stderr and "lo <= hi" in proc.stderr


def test_bad_arguments_exit_2_with_one_line(tmp_path):
    proc = montecarlo(tmp_path, "--runs", "3", "--wind-speed", "2:1")
    assert proc.returncode == 2 and "--wind-speed" in proc.stderr
    frozen = {**SHORT_SQUARE, "phases": [SHORT_SQUARE["phases"][0],
                                          {"at_s": 10, "mode": "frozen", "average_s": 5}]}
    proc = montecarlo(tmp_path, "--runs", "2", scenario=frozen)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1


def test_the_metrics_do_not_depend_on_how_many_threads_fly_them(monkeypatch):
    """The airships fly in one group of columns per core, one thread each; each airship's flight
    is its own, so 1 or 3 groups give the same metrics bit for bit."""
    import sim.plant
    from flight.montecarlo import WindDraws, fly_montecarlo
    from telemetry.scenario import parse_scenario

    scenario = parse_scenario(SHORT_SQUARE)
    draws = WindDraws.uniform(7, 4, (0.0, 1.0), (0.0, 360.0), (0.0, 0.2))
    metrics = []
    for cores in ({0}, {0, 1, 2}):
        monkeypatch.setattr(sim.plant.os, "sched_getaffinity", lambda pid, cores=cores: cores)
        metrics.append(fly_montecarlo(scenario, draws))
    assert metrics[0].shape == (7, 6) and np.all(metrics[0][:, 0] == 1)
    assert np.array_equal(metrics[0], metrics[1], equal_nan=True)


def test_idle_and_manual_phases_fly_too_whatever_the_threads(monkeypatch):
    """Open-loop phases fly in the same groups as the closed-loop ones: the energy of an idle
    and a manual phase is the commanded thrust's integral over their ticks, and the airships
    fly on from them into the closed-loop phases, with 1 or 3 groups alike."""
    import sim.plant
    from flight.montecarlo import METRICS, WindDraws, fly_montecarlo
    from telemetry.scenario import parse_scenario

    open_loop = [{"at_s": 0, "mode": "idle"},
                 {"at_s": 2, "mode": "manual", "thrust_n": [1.8] * 4, "servo_deg": [0, 0, 0, 0]}]
    draws = WindDraws.uniform(5, 3, (0.0, 1.0), (0.0, 360.0), (0.0, 0.2))
    manual = fly_montecarlo(parse_scenario({**SHORT_SQUARE, "duration_s": 10, "phases": open_loop}), draws)
    assert np.allclose(manual[:, METRICS.index("energy_ns")], 4 * 1.8 * 401 * 0.02)  # ticks 100..500
    mixed = parse_scenario({**SHORT_SQUARE, "phases": [
        *open_loop, *({**p, "at_s": p["at_s"] + 7.3} for p in SHORT_SQUARE["phases"])]})
    metrics = []
    for cores in ({0}, {0, 1, 2}):
        monkeypatch.setattr(sim.plant.os, "sched_getaffinity", lambda pid, cores=cores: cores)
        metrics.append(fly_montecarlo(mixed, draws))
    assert np.all(metrics[0][:, 0] == 1)
    assert np.array_equal(metrics[0], metrics[1], equal_nan=True)


def test_noisy_sensors_give_each_run_its_own_noise_whatever_the_threads(monkeypatch):
    """With the outdoor sensors (sgps) each airship flies on its own sensor noise: 1 or 3 groups
    give the same metrics, through a manual phase in which nobody measures; the flights differ
    from those on the true state, and complete all the same."""
    import sim.plant
    from flight.montecarlo import METRICS, WindDraws, fly_montecarlo
    from telemetry.scenario import parse_scenario

    phases = [{"at_s": 0, "mode": "manual", "thrust_n": [1.8] * 4, "servo_deg": [0, 0, 0, 0]},
              *({**p, "at_s": p["at_s"] + 3.1} for p in SHORT_SQUARE["phases"])]
    draws = WindDraws.uniform(5, 3, (0.0, 0.6), (0.0, 360.0), (0.0, 0.1))
    noisy = parse_scenario({**SHORT_SQUARE, "sensors": "sgps", "phases": phases})
    metrics = []
    for cores in ({0}, {0, 1, 2}):
        monkeypatch.setattr(sim.plant.os, "sched_getaffinity", lambda pid, cores=cores: cores)
        metrics.append(fly_montecarlo(noisy, draws))
    assert np.array_equal(metrics[0], metrics[1], equal_nan=True)
    ideal = fly_montecarlo(parse_scenario({**SHORT_SQUARE, "phases": phases}), draws)
    assert np.all(metrics[0][:, 0] == 1) and np.all(ideal[:, 0] == 1)
    energy = METRICS.index("energy_ns")
    assert np.all(np.abs(metrics[0][:, energy] - ideal[:, energy]) > 0.01)


def test_interrupted_mid_flight_it_stops_within_a_chunk(tmp_path):
    """Ctrl-C while the airships fly (the progress bar moving) ends the command at once, with one
    line and exit status 130, not when the groups of airships would have finished: 8 million
    airship-seconds take 30 s or more on the fastest machine here, a chunk a fraction of a
    second."""
    path = tmp_path / "s.json"
    path.write_text(json.dumps({**SHORT_SQUARE, "duration_s": 4000}))
    proc = subprocess.Popen([sys.executable, "-m", "cli.main", "montecarlo", str(path), "--runs", "2000"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    seen, deadline = b"", time.monotonic() + 120
    while not re.search(rb"\b[1-9][0-9]*/4000", seen) and time.monotonic() < deadline:  # flown > 0 s
        byte = proc.stderr.read(1)
        if not byte:
            break
        seen += byte
    assert re.search(rb"\b[1-9][0-9]*/4000", seen), seen
    interrupted = time.monotonic()
    proc.send_signal(signal.SIGINT)
    err = proc.communicate(timeout=120)[1].decode()
    assert time.monotonic() - interrupted < 10
    assert proc.returncode == 130 and "Traceback" not in err
    assert err.rstrip().endswith("\rairship-gs montecarlo: interrupted")  # after the bar, on its cleared line


def test_piped_into_head_it_stops_quietly(tmp_path):
    """`airship-gs montecarlo ... | head -1`: no traceback when the reader goes (exit 141, as a
    shell reports SIGPIPE)."""
    path = tmp_path / "s.json"
    path.write_text(json.dumps(SHORT_SQUARE))
    proc = subprocess.Popen([sys.executable, "-m", "cli.main", "montecarlo", str(path), "--runs", "2", "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # gone before the command prints
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 141 and err == b""
