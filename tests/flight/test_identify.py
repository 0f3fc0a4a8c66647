"""`airship-gs identify` (flight.identify) on synthetic truth: scenarios that excite the airship are
flown with parameters moved from the Mk-II's, with the dgps and sgps sensors, written as CSV and
identified from it. Each parameter the log excites comes back within 10 % and inside its own
95 % interval; one it does not excite is reported as poorly identified, and a saved preset keeps
the preset's value of it. Bad logs exit 2 with one line."""

from __future__ import annotations

import csv
import json
import math
import struct
import subprocess
import sys

import numpy as np
import pytest

from flight.identify import (
    CHANNEL_SIGMA,
    Identification,
    identify,
    load_log,
    parse_key,
)
from flight.open_loop import CHANNELS, fly_segments, segment_states, stack_models
from flight.outputs import UsageError
from flight.scenario_run import run
from sim.dynamics import build_model
from sim.params import load_params
from telemetry.columns import COLUMNS, NUMERIC_COLUMNS
from telemetry.csvlog import write_csv

TRUTH = {"C_d": 0.67 * 1.3, "m22": 4.672 * 0.8, "k_omega": 4.42 * 0.7, "r_cg": [0.027, 0.0, 0.04]}
TRUE = {"C_d": TRUTH["C_d"], "m22": TRUTH["m22"], "k_omega": TRUTH["k_omega"], "r_cg.z": 0.04, "m11": 0.646}
FOUR = ["C_d", "m22", "k_omega", "r_cg.z"]


def closed_loop(at_s: float, **setpoints: float) -> dict:
    return {"at_s": at_s, "mode": "closed_loop", "setpoints": setpoints}


def excited_scenario(sensors: str, seed: int = 3) -> dict:
    """200 s that excite every parameter of FOUR: pitch steps (sec 3.2.1), forward-speed steps,
    yaw-rate steps at 40 and 80 deg/s (sec 4.2.5), the thrusts frozen at 1 m/s (the Munk test,
    sec 4.2.8), a climb to 12 m with pitch and speed steps, and a drop (sec 4.2.3)."""
    return {
        "name": "identification manoeuvres", "duration_s": 200, "sensors": sensors, "seed": seed,
        "params": TRUTH, "initial": {"height_m": 8},
        "phases": [closed_loop(0, roll_deg=0, pitch_deg=0, yaw_deg=0, u_mps=0, height_m=8),
                   closed_loop(10, pitch_deg=10), closed_loop(20, pitch_deg=-5),
                   closed_loop(30, pitch_deg=0, u_mps=1.0), closed_loop(45, u_mps=0.3),
                   closed_loop(55, yaw_rate_dps=40), closed_loop(75, yaw_rate_dps=80),
                   closed_loop(90, yaw_rate_dps=0), closed_loop(100, u_mps=1.0),
                   {"at_s": 115, "mode": "frozen", "average_s": 5.0},
                   closed_loop(127, roll_deg=0, pitch_deg=0, u_mps=0, height_m=12, yaw_rate_dps=0),
                   closed_loop(150, pitch_deg=8), closed_loop(160, pitch_deg=0, u_mps=0.6),
                   closed_loop(170, u_mps=0),
                   {"at_s": 185, "mode": "manual", "thrust_n": [0] * 4, "servo_deg": [0] * 4}]}


def hover_scenario() -> dict:
    """60 s of hover with pitch and height steps, outdoors (sgps): nothing accelerates the hull
    along its axis, so m11 (the axial added mass) is not excited."""
    return {"name": "pitch and height steps", "duration_s": 60, "sensors": "sgps", "seed": 5, "params": TRUTH,
            "initial": {"height_m": 4},
            "phases": [closed_loop(0, roll_deg=0, pitch_deg=0, yaw_deg=0, u_mps=0, height_m=4),
                       closed_loop(10, pitch_deg=10), closed_loop(20, pitch_deg=-5),
                       closed_loop(30, pitch_deg=0, height_m=5), closed_loop(45, height_m=4)]}


def fly_columns(document: dict) -> tuple[dict[str, np.ndarray], list[str]]:
    from telemetry.scenario import parse_scenario
    values, modes, _ = run(parse_scenario(document))
    return {name: values[:, j] for j, name in enumerate(NUMERIC_COLUMNS)}, modes


def with_sensor_noise(columns: dict[str, np.ndarray], seed: int = 1) -> dict[str, np.ndarray]:
    """The logged channels as the sensors would give them: white noise of CHANNEL_SIGMA (the
    simulator logs the true state)."""
    rng = np.random.default_rng(seed)
    noisy = dict(columns)
    for column, sigma in CHANNEL_SIGMA.items():
        noisy[column] = columns[column] + sigma * rng.standard_normal(len(columns[column]))
    noisy["down_m"] = -noisy["height_m"]
    return noisy


def write_log(path, columns, modes):
    write_csv(path, columns, modes)
    return str(path)


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("logs")
    dgps, modes = fly_columns(excited_scenario("dgps"))
    sgps, sgps_modes = fly_columns(excited_scenario("sgps", seed=4))
    hover, hover_modes = fly_columns(hover_scenario())
    return {"dgps": write_log(folder / "dgps.csv", dgps, modes),
            "sgps-noisy": write_log(folder / "sgps-noisy.csv", with_sensor_noise(sgps), sgps_modes),
            "hover": write_log(folder / "hover.csv", hover, hover_modes),
            "columns": dgps, "modes": modes, "folder": folder}


def assert_recovered(result: Identification, keys, tolerance=0.10):
    for key in keys:
        i = result.keys.index(key)
        fitted, (lo, hi), true = result.fitted[i], result.interval[i], TRUE[key]
        assert abs(fitted / true - 1) < tolerance, (key, fitted, true, result.table())
        assert lo <= true <= hi, (key, lo, hi, true, result.table())
        assert result.verdicts[i] == "identified", result.table()


def test_the_model_flies_the_log_it_made(logs):
    """The true parameters reproduce a simulated log from its commands, wind and states (the
    open-loop kernel is the plant's own integrator, commands held over each tick)."""
    cols = load_log(logs["dgps"])
    length = 250
    starts = np.arange(0, 9000, length, dtype=np.int64)
    x0, act0 = segment_states(cols, starts)
    cmds = np.ascontiguousarray(np.stack([cols[f"thrust{i}_cmd_n"] for i in range(1, 5)]
                                         + [np.radians(cols[f"servo{i}_cmd_deg"]) for i in range(1, 5)], axis=1))
    winds = np.ascontiguousarray(np.stack([cols[c] for c in ("wind_n_mps", "wind_e_mps", "wind_d_mps")], axis=1))
    models = stack_models([build_model(load_params("mk2", TRUTH)), build_model(load_params("mk2"))])
    out = np.empty((2, len(starts), length, len(CHANNELS)))
    fly_segments(np.stack([x0, x0]), act0, cmds, winds, starts, length, 0.02, 2, models, out)
    logged = np.stack([np.stack([cols[c][s + 1:s + 1 + length] for c in CHANNELS], axis=1) for s in starts])
    error = out - logged[None]
    error[..., CHANNELS.index("yaw_deg")] = (error[..., CHANNELS.index("yaw_deg")] + 180) % 360 - 180
    assert np.abs(error[0]).max() < 1e-6  # the CSV's 10 digits
    assert np.abs(error[1]).max() > 1.0  # the Mk-II's parameters do not


def test_four_parameters_from_a_dgps_log(logs):
    result = identify(load_log(logs["dgps"]), FOUR)
    assert_recovered(result, FOUR, tolerance=0.01)
    assert all(result.rms_after[c] < 0.01 * result.rms_before[c] for c in result.channels)
    assert result.params == {"C_d": pytest.approx(TRUTH["C_d"], rel=1e-3), "m22": pytest.approx(TRUTH["m22"], rel=1e-3),
                             "k_omega": pytest.approx(TRUTH["k_omega"], rel=1e-3),
                             "r_cg": [0.027, 0.0, pytest.approx(0.04, rel=1e-3)]}


def test_four_parameters_from_a_noisy_sgps_log(logs):
    """The sgps flight with the sensors' noise added to the logged channels: each segment then
    starts from a noisy state too, and the intervals (segment-clustered) still hold the truth."""
    result = identify(load_log(logs["sgps-noisy"]), FOUR)
    assert_recovered(result, FOUR)
    assert all(result.rms_after[c] < result.rms_before[c] for c in result.channels)


def test_a_parameter_the_log_does_not_excite_is_poorly_identified(logs, tmp_path):
    progress: list[float] = []
    result = identify(load_log(logs["hover"]), ["r_cg.z", "m11"], progress=progress.append)
    assert_recovered(result, ["r_cg.z"])
    verdict = result.verdicts[result.keys.index("m11")]
    assert verdict.startswith("poorly identified") and "forward-speed steps" in verdict, result.table()
    lo, hi = result.interval[1]
    assert hi - lo > 0.5 * TRUE["m11"]  # an honest, wide interval, not a confident wrong number
    assert "m11" not in result.params and result.params["r_cg"][2] == pytest.approx(0.04, rel=0.1)
    assert progress == sorted(progress) and progress[-1] == 1.0 and len(progress) == result.evaluations + 1

    json.dumps(result.to_dict(), allow_nan=False)
    result.write(tmp_path / "out")
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["after.png", "before.png", "params.json",
                                                                   "report.md"]
    saved = json.loads((tmp_path / "out" / "params.json").read_text())
    assert load_params("mk2", saved).r_cg[2] == pytest.approx(0.04, rel=0.1)
    assert "poorly identified" in (tmp_path / "out" / "report.md").read_text()


def test_a_window_of_the_log(logs):
    """--from/--to: the yaw-rate steps and the Munk test (50-130 s) give the four."""
    result = identify(load_log(logs["dgps"]), FOUR, t_from=50, t_to=130)
    assert result.window == (50.0, 130.0) and result.segments == 16
    assert_recovered(result, FOUR)


@pytest.mark.parametrize("key, field, index", [("C_d", "C_d", ()), ("r_cg.z", "r_cg", (2,)),
                                                ("J.zz", "J", (8,)), ("J.xz", "J", (2, 6))])
def test_keys(key, field, index):
    parsed = parse_key(key)
    assert (parsed.field, parsed.index) == (field, index)


@pytest.mark.parametrize("key, message", [("foo", "fit: foo: unknown parameter"),
                                          ("nu", "fit: nu: is not in the model's equations of motion"),
                                          ("r_cg", "fit: r_cg: give a component of r_cg"),
                                          ("J.zw", "fit: J.zw: give a component of J")])
def test_bad_keys(key, message):
    with pytest.raises(UsageError, match=message):
        parse_key(key)


def test_a_stored_flight(logs, tmp_path):
    """flight:ID reads the server's samples table."""
    import sqlalchemy as sa

    from server.db.models import Base, Flight, samples
    url = f"sqlite:///{tmp_path / 'db.sqlite3'}"
    engine = sa.create_engine(url)
    Base.metadata.create_all(engine)
    cols, modes = logs["columns"], logs["modes"]
    rows = [{"flight_id": 1, "seq": k, "mode": modes[k],
             **{c: (None if math.isnan(cols[c][k]) else float(cols[c][k])) for c in NUMERIC_COLUMNS}}
            for k in range(0, 1000)]
    with engine.begin() as conn:
        conn.execute(sa.insert(Flight.__table__).values(id=1, source="sim"))
        conn.execute(sa.insert(samples), rows)
    engine.dispose()
    loaded = load_log("flight:1", url)
    assert np.array_equal(loaded["thrust3_cmd_n"], cols["thrust3_cmd_n"][:1000])
    with pytest.raises(UsageError, match="flight:2: no such flight"):
        load_log("flight:2", url)
    with pytest.raises(UsageError, match="needs the database"):
        load_log("flight:1")


# ----- the command line -------------------------------------------------------------------------
def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "cli.main", "identify", *args], capture_output=True,
                          timeout=300, cwd=cwd)


def test_the_command(logs, tmp_path):
    out = tmp_path / "calibration"
    proc = cli(logs["dgps"], "--fit", ",".join(FOUR), "--out", str(out))
    text = proc.stdout.decode()
    assert proc.returncode == 0, proc.stderr.decode()
    assert "95 % interval" in text and "RMS before" in text and "identified" in text
    assert {p.name for p in out.iterdir()} == {"params.json", "report.md", "before.png", "after.png"}
    saved = json.loads((out / "params.json").read_text())
    assert saved["k_omega"] == pytest.approx(TRUTH["k_omega"], rel=0.01)
    assert load_params("mk2", saved).r_cg[2] == pytest.approx(0.04, rel=0.01)


def one_line(proc) -> str:
    lines = proc.stderr.decode().strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr.decode()
    return lines[0]


def write_columns(path, columns: dict[str, np.ndarray], names):
    with open(path, "w", newline="") as stream:
        writer = csv.writer(stream)
        writer.writerow(names)
        for k in range(len(columns["t_s"])):
            writer.writerow(["" if math.isnan(columns[c][k]) else f"{columns[c][k]:.10g}" for c in names])


def quadcopter_tlog(path):
    """A quadrotor's telemetry (pymavlink): HEARTBEAT of MAV_TYPE_QUADROTOR and ATTITUDE at 50 Hz."""
    from telemetry.mavlink.dialect import mavlink
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    with open(path, "wb") as stream:
        for k in range(1000):
            messages = [mavlink.MAVLink_attitude_message(20 * k, 0.0, 0.01, 0.5, 0.0, 0.0, 0.0)]
            if k % 50 == 0:
                messages.insert(0, mavlink.MAVLink_heartbeat_message(
                    mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, mavlink.MAV_STATE_ACTIVE, 3))
            for message in messages:
                stream.write(struct.pack(">Q", int(1.7e15 + 20_000 * k)) + message.pack(mav))


def test_bad_logs(logs, tmp_path):
    cols = logs["columns"]
    no_thrust = [c for c in COLUMNS if c != "mode" and "thrust" not in c]
    write_columns(tmp_path / "no-thrust.csv", cols, no_thrust)
    short = {c: v[:150] for c, v in cols.items()}
    write_csv(tmp_path / "short.csv", short, logs["modes"][:150])
    blank = dict(cols)
    blank["servo2_cmd_deg"] = cols["servo2_cmd_deg"].copy()
    blank["servo2_cmd_deg"][500:510] = np.nan
    write_csv(tmp_path / "nan.csv", blank, logs["modes"])
    quadcopter_tlog(tmp_path / "quad.tlog")
    out = tmp_path / "out"
    cases = {
        "no-thrust.csv": "no thrust columns (thrust1_cmd_n .. thrust4_cmd_n)",
        "short.csv": "too short: 3.0 s of samples; identification needs at least 10 s",
        "nan.csv": "NaNs (blank cells) in servo2_cmd_deg: 10 samples, the first at t = 10.00 s",
        "quad.tlog": "a quadcopter's log (HEARTBEAT type MAV_TYPE_QUADROTOR)",
        "missing.csv": "missing.csv: no such file",
    }
    for name, message in cases.items():
        line = one_line(cli(str(tmp_path / name), "--fit", "C_d", "--out", str(out)))
        assert line.startswith("airship-gs identify: ") and message in line, line
    assert message in one_line(cli(str(tmp_path / "missing.csv"), "--fit", "C_d"))
    assert "fit: foo: unknown parameter" in one_line(cli(logs["dgps"], "--fit", "C_d,foo", "--out", str(out)))
    assert "too short" in one_line(cli(logs["dgps"], "--fit", "C_d", "--from", "100", "--to", "105",
                                       "--out", str(out)))
    assert not out.exists() or not any(out.iterdir())  # nothing written


def test_an_airships_tlog_reads_back(logs, tmp_path):
    """A .tlog of the simulated vehicle's telemetry (the SITL's streamer) gives the log's channels."""
    from telemetry.mavlink.dialect import mavlink
    from telemetry.mavlink.encoder import TelemetryStreamer
    cols, modes = logs["columns"], logs["modes"]
    streamer = TelemetryStreamer(origin=(43.0, -79.0, 100.0))
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    with open(tmp_path / "airship.tlog", "wb") as stream:
        for k in range(1000):
            sample = {c: (None if math.isnan(cols[c][k]) else float(cols[c][k])) for c in NUMERIC_COLUMNS}
            sample["mode"] = modes[k]
            for message in streamer.messages(sample, k):
                stream.write(struct.pack(">Q", int(1.7e15 + 20_000 * k)) + message.pack(mav))
    loaded = load_log(str(tmp_path / "airship.tlog"))
    assert len(loaded["t_s"]) >= 999 and np.allclose(np.diff(loaded["t_s"]), 0.02)
    n = len(loaded["t_s"])
    first = 1000 - n  # the samples before every stream was heard are left out
    assert first <= 1
    assert np.allclose(loaded["thrust1_cmd_n"], cols["thrust1_cmd_n"][first:first + n], atol=1e-5)
    assert np.allclose(loaded["u_mps"], cols["u_mps"][first:first + n], atol=1e-3)
