"""Bad input on the command line: exit status 2 with one line naming what is wrong, before
anything flies, and no output left behind (scenario values the controller would refuse
mid-flight, unreadable scenario files, bad arguments, unusable databases)."""

import json
import os
import subprocess
import sys

import pytest

from control.controller import SETPOINT_RANGE
from telemetry.scenario import SEED_MAX, ScenarioError, parse_scenario

HOVER = {"at_s": 0, "mode": "closed_loop", "setpoints": {"height_m": 2}}
WAYPOINTS = [[0, 0, -2], [5, 0, -2]]


def cli(*args, preexec_fn=None, cwd=None):
    return subprocess.run([sys.executable, "-m", "cli.main", *args], capture_output=True, timeout=120,
                          preexec_fn=preexec_fn, cwd=cwd)


def one_line(proc) -> str:
    """The single stderr line of a run refused as bad input (exit status 2)."""
    lines = proc.stderr.decode().strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr.decode()
    return lines[0]


def scenario(*phases, **keys):
    return {"duration_s": 10, "phases": [HOVER, *phases], **keys}


def waypoint(**keys):
    return {"at_s": 5, "mode": "waypoint", "waypoints": WAYPOINTS, **keys}


@pytest.mark.parametrize("doc, message", [
    (scenario(gains={"height": {"P": 99}}), "gains.height.P: 99 is out of range [0, 20] N/m"),
    (scenario(gains={"roll": {"D": 5}}), "gains.roll.D: 5 is out of range [0, 2] N/(deg/s)"),
    (scenario({"at_s": 5, "mode": "manual", "thrust_n": [1, 50, 1, 1], "servo_deg": [0, 0, 0, 0]}),
     "phases[1].thrust_n[1]: must be <= 10 (params.thrust_max), got 50"),
    (scenario(initial={"thrust1_n": 100}), "initial.thrust1_n: 100 is out of range [0, 10] N (thrust_max)"),
    (scenario(initial={"pitch_deg": 200}), "initial.pitch_deg: must be <= 90, got 200"),
    (scenario({"at_s": 5, "mode": "closed_loop", "setpoints": {"u_mps": 1e6}}),
     f"phases[1].setpoints.u_mps: must be <= {SETPOINT_RANGE['u_mps'][1]:g}"),
    (scenario({"at_s": 5, "mode": "closed_loop", "setpoints": {"yaw_rate_dps": -1e9}}),
     "phases[1].setpoints.yaw_rate_dps: must be >= -180"),
    (scenario({"at_s": 5, "mode": "closed_loop", "setpoints": {"height_m": 2000}}),
     f"phases[1].setpoints.height_m: must be <= {SETPOINT_RANGE['height_m'][1]:g}, got 2000"),
    (scenario(waypoint(u_d_mps=50)), "phases[1].u_d_mps: must be <= 5, got 50"),
    (scenario(waypoint(switch_radius_m=500)), "phases[1].switch_radius_m: must be <= 100, got 500"),
    (scenario(waypoint(hlc={"kp_chi": 99})), "phases[1].hlc.kp_chi: must be <= 5, got 99"),
    (scenario(waypoint(hlc={"K_P_chi": 0.1})), "phases[1].hlc.K_P_chi: unknown key"),
    (scenario(waypoint(hlc={"law": 1})), "phases[1].hlc.law: unknown key"),
    (scenario({"at_s": 5, "mode": "frozen", "average_s": 1000}),
     "phases[1].average_s: must be <= 60 (the controller's command history), got 1000"),
    (scenario(seed=SEED_MAX + 1), "seed: must be at most 2**63 - 1"),
    (scenario(dt_s=1e-9), "dt_s: must be >= 0.001, got 1e-09"),
    (scenario(dt_s=0.001, duration_s=86_400), "duration_s: 86400 s at dt_s 0.001 are 86400000 ticks"),
    (scenario({"at_s": 5, "mode": 3}), "phases[1].mode: must be a string, got 3"),
])
def test_what_the_controller_would_refuse_mid_flight_is_refused_before(doc, message):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(doc)
    assert str(info.value).startswith(message)


def test_the_limits_are_the_controllers_and_the_parameters():
    parse_scenario(scenario(seed=SEED_MAX, dt_s=0.001, gains={"height": {"P": 20}}))
    stronger = {"at_s": 5, "mode": "manual", "thrust_n": [15, 15, 15, 15], "servo_deg": [0, 0, 0, 0]}
    parse_scenario(scenario(stronger, params={"thrust_max": 20}, initial={"thrust1_n": 15}))
    parse_scenario(scenario(waypoint(u_d_mps=5, switch_radius_m=100, hlc={"kp_chi": 5})))


def test_the_whole_document_is_checked_before_anything_flies(tmp_path):
    """A bad last phase: exit 2 at once, not a traceback after flying the phases before it."""
    path, out = tmp_path / "s.json", tmp_path / "out.csv"
    path.write_text(json.dumps(scenario({"at_s": 3, "mode": "closed_loop", "setpoints": {"u_mps": 0}},
                                        {"at_s": 6, "mode": "closed_loop", "setpoints": {"height_m": 2000}})))
    line = one_line(cli("simulate", str(path), "--csv", str(out), "--quiet"))
    assert line.startswith("airship-gs simulate: phases[2].setpoints.height_m: must be <=")
    assert sorted(tmp_path.iterdir()) == [path]


def test_a_scenario_that_is_not_utf8_or_a_closed_stdin_is_one_line(tmp_path):
    path = tmp_path / "latin1.json"
    path.write_bytes(json.dumps(scenario(name="caf\u00e9"), ensure_ascii=False).encode("latin-1"))
    assert "not UTF-8 text" in one_line(cli("simulate", str(path), "--quiet"))
    closed = cli("simulate", "-", "--quiet", preexec_fn=lambda: os.close(0))
    assert one_line(closed) == "airship-gs simulate: -: standard input is closed"


def test_montecarlo_seed_and_negative_ranges(tmp_path):
    path, out = tmp_path / "s.json", tmp_path / "mc.csv"
    path.write_text(json.dumps({"duration_s": 3, "phases": [HOVER]}))
    assert "--seed" in one_line(cli("montecarlo", str(path), "--runs", "2", "--seed", "-1", "--quiet"))
    assert "must not be negative" in one_line(
        cli("montecarlo", str(path), "--runs", "2", "--wind-speed", "-1:2", "--quiet"))
    proc = cli("montecarlo", str(path), "--runs", "3", "--wind-from", "-90:-10", "--csv", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr.decode()
    from_deg = [float(row.split(",")[2]) for row in out.read_text().splitlines()[1:]]
    assert len(from_deg) == 3 and all(-90 <= d <= -10 for d in from_deg)


def test_db_upgrade_of_an_unusable_database_is_one_line(tmp_path):
    folder = tmp_path / "folder"
    folder.mkdir()
    garbage = tmp_path / "garbage.sqlite"
    garbage.write_bytes(b"not a database, not at all" * 40)
    for url in (f"sqlite:///{folder}", f"sqlite:///{garbage}", "sqlite:////proc/none/x.sqlite"):
        assert url in one_line(cli("db", "upgrade", "--db", url))
    assert "--db: must not be empty" in one_line(cli("db", "upgrade", "--db", "", cwd=tmp_path))
    assert not (tmp_path / "data").exists()  # not the default database in ./data
