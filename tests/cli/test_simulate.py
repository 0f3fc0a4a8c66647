"""`airship-gs simulate`: the headless scenario runner, end to end through the real CLI."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from telemetry.columns import COLUMNS
from telemetry.csvlog import read_csv

MANUAL = {
    "name": "manual hover trim", "duration_s": 4, "seed": 3,
    "initial": {"height_m": 5.0},
    "wind": {"speed_mps": 0.5, "from_deg": 90, "gust": {"model": "dryden", "sigma_mps": 0.3}},
    "phases": [{"at_s": 0, "mode": "manual", "thrust_n": [2, 1.5, 1.5, 2], "servo_deg": [0, 0, 0, 0]},
               {"at_s": 2, "mode": "manual", "thrust_n": [2, 2, 2, 2], "servo_deg": [30, 30, 30, 30]}],
}


def simulate(tmp_path, scenario, *extra, stdin=None, env=None):
    src = "-"
    if stdin is None:
        path = tmp_path / "scenario.json"
        path.write_text(json.dumps(scenario) if isinstance(scenario, dict) else scenario)
        src = str(path)
    out = tmp_path / "out.csv"
    proc = subprocess.run([sys.executable, "-m", "cli.main", "simulate", src, "--csv", str(out), *extra],
                          input=stdin, capture_output=True, text=True, timeout=120,
                          env=None if env is None else {**os.environ, **env})
    return proc, out


def test_manual_scenario_writes_every_flight_log_column(tmp_path):
    proc, out = simulate(tmp_path, MANUAL, "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    header = out.read_text().splitlines()[0].split(",")
    assert header[:len(COLUMNS)] == list(COLUMNS)
    log = read_csv(out)
    assert len(log["t_s"]) == 201
    assert log["t_s"][-1] == pytest.approx(4.0)
    assert set(log["mode"]) == {"manual"}
    # Servos at 30 deg after 2 s: the airship accelerates forward; wind blows toward the west.
    assert log["servo1_deg"][-1] == pytest.approx(30.0)
    assert log["u_mps"][-1] > log["u_mps"][100]
    assert log["wind_e_mps"].mean() < 0
    assert np.isnan(log["xtrack_m"]).all()  # no wayline: blank cells


def test_same_seed_gives_the_same_log_bit_for_bit(tmp_path):
    first, out = simulate(tmp_path, MANUAL, "--quiet")
    text = out.read_text()
    again, out = simulate(tmp_path, MANUAL, "--quiet")
    assert again.returncode == first.returncode == 0
    assert out.read_text() == text
    other, out = simulate(tmp_path, {**MANUAL, "seed": 4}, "--quiet")
    assert out.read_text() != text


def test_numbers_keep_at_least_seven_significant_digits(tmp_path):
    proc, out = simulate(tmp_path, MANUAL, "--quiet")
    row = dict(zip(COLUMNS, out.read_text().splitlines()[150].split(",")))
    digits = row["north_m"].lstrip("-").replace(".", "").lstrip("0").split("e")[0]
    assert len(digits) >= 7


def test_reads_the_scenario_from_stdin_and_writes_a_plot(tmp_path):
    plot = tmp_path / "o.png"
    proc, out = simulate(tmp_path, None, "--quiet", "--plot", str(plot), stdin=json.dumps(MANUAL))
    assert proc.returncode == 0, proc.stderr
    assert out.exists() and plot.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("patch, key", [
    ({"duration_s": -1}, "duration_s"),
    ({"bogus": 1}, "bogus"),
    ({"seed": "one"}, "seed"),
    ({"params": {"k_omegaa": 1.0}}, "params.k_omegaa"),
    ({"params": {"J": [1, 2]}}, "params.J"),
    ({"phases": [{"at_s": 0, "mode": "manual", "thrust_n": [1, 1, 1], "servo_deg": [0, 0, 0, 0]}]},
     "phases[0].thrust_n"),
    ({"phases": [MANUAL["phases"][1], MANUAL["phases"][0]]}, "phases[0].at_s"),
])
def test_bad_input_exits_2_with_one_line_naming_the_key_and_writes_nothing(tmp_path, patch, key):
    proc, out = simulate(tmp_path, {**MANUAL, **patch})
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and key in lines[0], proc.stderr
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [tmp_path / "scenario.json"]


def test_nan_in_the_document_is_rejected(tmp_path):
    text = json.dumps(MANUAL).replace('"speed_mps": 0.5', '"speed_mps": NaN')
    proc, out = simulate(tmp_path, text)
    assert proc.returncode == 2 and "wind.speed_mps" in proc.stderr
    assert not out.exists()


def test_long_runs_show_a_progress_bar_unless_quiet(tmp_path):
    quick = {"AIRSHIP_GS_PROGRESS_AFTER_S": "0"}  # what a long run shows, without waiting for one
    proc, _ = simulate(tmp_path, MANUAL, env=quick)
    assert proc.returncode == 0 and "tick" in proc.stderr
    proc, _ = simulate(tmp_path, MANUAL, "--quiet", env=quick)
    assert proc.returncode == 0 and proc.stderr == ""
    proc, _ = simulate(tmp_path, MANUAL)  # a 4 s flight takes well under the default 2 s
    assert proc.returncode == 0 and proc.stderr == ""


def test_a_waypoint_phase_flies_its_own_guidance_settings_none_carried_from_the_last():
    from flight.scenario_run import run
    from telemetry.columns import NUMERIC_COLUMNS
    from telemetry.scenario import parse_scenario

    legs = [[0, 0, -3], [0, 20, -3]]
    scenario = parse_scenario({"duration_s": 30, "phases": [
        {"at_s": 0, "mode": "waypoint", "waypoints": legs, "u_d_mps": 0.5, "switch_radius_m": 6},
        {"at_s": 15, "mode": "waypoint", "waypoints": legs}]})
    values, _, _ = run(scenario)
    u_d = values[:, NUMERIC_COLUMNS.index("u_d_mps")]
    t = values[:, NUMERIC_COLUMNS.index("t_s")]
    assert np.all(u_d[(t > 1) & (t < 14)] == 0.5) and np.all(u_d[(t > 16) & (t < 20)] == 1.0)
