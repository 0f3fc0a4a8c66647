"""Calibration over REST (POST /api/flights/{id}/calibrate, GET /api/calibrations/{job}) and the
parameter presets (GET/POST /api/presets, flown by POST /api/session), on a real server."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import sqlalchemy as sa

from flight.scenario_run import run
from server.db.models import Flight, samples
from server.runtime.calibrations import Calibrations
from telemetry.columns import INTEGER_COLUMNS, NUMERIC_COLUMNS
from telemetry.scenario import parse_scenario
from tests.waiting import wait_until

# Speed steps at a held height and heading: the cross-flow and axial drag show in u and w.
SPEED_STEPS = {"name": "speed steps", "duration_s": 30, "initial": {"height_m": 3.0},
               "phases": [{"at_s": 0, "mode": "closed_loop", "setpoints": {"height_m": 3, "u_mps": 0, "yaw_deg": 0}},
                          {"at_s": 4, "mode": "closed_loop", "setpoints": {"u_mps": 1.5}},
                          {"at_s": 14, "mode": "closed_loop", "setpoints": {"u_mps": 0.3, "height_m": 4}},
                          {"at_s": 22, "mode": "closed_loop", "setpoints": {"u_mps": 1.0}}]}
CALIBRATION_S = 300.0  # a fresh clone compiles the identification's kernels on the first job


def store_flight(engine, scenario: dict, **flight) -> int:
    """A completed flight whose samples are `scenario` flown headless (as `simulate` writes it)."""
    values, modes, _ = run(parse_scenario(scenario))
    rows = []
    for seq, (row, mode) in enumerate(zip(values, modes)):
        out = {"flight_id": None, "seq": seq, "mode": mode}
        for name, v in zip(NUMERIC_COLUMNS, row):
            out[name] = None if not math.isfinite(v) else int(v) if name in INTEGER_COLUMNS else float(v)
        rows.append(out)
    with engine.begin() as conn:
        flight_id = conn.execute(sa.insert(Flight).values(
            status="completed", source="sim", config={}, gains={}, sample_count=len(rows),
            duration_s=float(values[-1, 0]), **flight)).inserted_primary_key[0]
        conn.execute(samples.insert(), [{**r, "flight_id": flight_id} for r in rows])
    return flight_id


@pytest.fixture(scope="module")
def flight_id(server) -> int:
    return store_flight(server.app.state.engine, SPEED_STEPS, preset="mk2")


def _detail(r) -> str:
    return json.dumps(r.json()["detail"])


def wait_for_job(api, job: str) -> dict:
    seen = []

    def finished():
        status = api.get(f"/api/calibrations/{job}").json()
        seen.append(status["progress"])
        return status if status["state"] != "running" else None
    status = wait_until(finished, CALIBRATION_S, f"calibration {job} to finish")
    assert seen == sorted(seen) and all(0 <= p <= 1 for p in seen)  # progress only goes forward
    return status


def test_a_stored_flight_calibrates_and_its_result_saves_as_a_preset_a_session_flies(server, api, flight_id):
    r = api.post(f"/api/flights/{flight_id}/calibrate", json={"fit": ["C_d"], "from_s": 2, "to_s": 30})
    assert r.status_code == 202, r.text
    started = r.json()
    assert started["state"] == "running" and started["fit"] == ["C_d"] and started["preset"] == "mk2"
    status = wait_for_job(api, started["job"])
    assert status["state"] == "done", status["error"]
    assert status["progress"] == 1.0 and status["error"] is None
    result = status["result"]
    (c_d,) = result["parameters"]
    assert c_d["key"] == "C_d" and c_d["preset"] == pytest.approx(0.67)
    fitted = c_d["fitted"]
    assert math.isfinite(fitted) and fitted > 0
    assert c_d["interval"][0] <= fitted <= c_d["interval"][1]
    assert c_d["verdict"] == "identified"  # the speed steps show the drag; the log is the model's own
    assert fitted == pytest.approx(0.67, rel=0.01)
    assert set(result["rms"]) >= {"u_mps", "w_mps", "height_m"}
    assert status["plots"] == ["before", "after"]
    for name in status["plots"]:
        png = api.get(f"/api/calibrations/{started['job']}/plots/{name}.png")
        assert png.status_code == 200 and png.headers["content-type"] == "image/png"
        assert png.content[:8] == b"\x89PNG\r\n\x1a\n"
    assert api.get(f"/api/calibrations/{started['job']}/plots/nothing.png").status_code == 404
    assert api.get(f"/api/calibrations/{started['job']}/plots/..%2Freport.md.png").status_code == 404

    # its params as a preset: listed, and a simulator session flies on it
    params = result["params"]
    assert params == {"C_d": pytest.approx(fitted)}
    r = api.post("/api/presets", json={"name": "speed-steps_fit", "params": params, "base": "mk2",
                                       "note": f"calibrated from flight {flight_id}"})
    assert r.status_code == 201, r.text
    listed = {p["name"]: p for p in api.get("/api/presets").json()["presets"]}
    assert {"mk2", "flight-2012-04-12", "flight-2012-04-15"} <= {n for n, p in listed.items() if p["builtin"]}
    assert listed["speed-steps_fit"]["params"]["C_d"] == pytest.approx(fitted)
    assert not listed["speed-steps_fit"]["builtin"] and listed["speed-steps_fit"]["base"] == "mk2"
    saved = json.loads((server.settings.data_dir / "presets" / "speed-steps_fit.json").read_text())
    assert saved["base"] == "mk2" and saved["params"]["C_d"] == pytest.approx(fitted)

    r = api.post("/api/session", json={"source": "sim", "preset": "speed-steps_fit"})
    assert r.status_code == 201, r.text
    try:
        source = server.app.state.runtime.current().source
        assert source.flight.params.C_d == pytest.approx(fitted)
        assert api.get("/api/session").json()["sim"]["preset"] == "speed-steps_fit"
    finally:
        flown = api.delete("/api/session").json()["flight_id"]
    flight = api.get(f"/api/flights/{flown}").json()
    assert flight["preset"] == "speed-steps_fit"
    with server.app.state.engine.connect() as conn:  # what the preset held when it flew
        config = conn.scalar(sa.select(Flight.config).where(Flight.id == flown))
    assert config["preset_saved"]["params"]["C_d"] == pytest.approx(fitted)


def test_bad_calibration_requests_name_the_field_and_start_nothing(server, api, flight_id):
    before = len(server.app.state.calibrations._jobs)
    for body, code, named in (
            ({"fit": ["C_dd"]}, 422, "fit"),
            ({"fit": []}, 422, "fit"),
            ({"fit": ["C_d", "C_d"]}, 422, "fit"),
            ({"fit": "C_d"}, 422, "fit"),
            ({}, 422, "fit"),
            ({"fit": ["C_d"], "from_s": 20, "to_s": 10}, 422, "from_s"),
            ({"fit": ["C_d"], "from_s": -1}, 422, "from_s"),
            ({"fit": ["C_d"], "from_s": 500}, 422, "from_s"),
            ({"fit": ["C_d"], "preset": "mk9"}, 422, "preset"),
            ({"fit": ["C_d"], "extra": 1}, 422, "extra")):
        r = api.post(f"/api/flights/{flight_id}/calibrate", json=body)
        assert r.status_code == code and named in _detail(r), (body, r.text)
    r = api.post("/api/flights/999999/calibrate", json={"fit": ["C_d"]})
    assert r.status_code == 404 and "flight_id" in _detail(r)
    assert api.get("/api/calibrations/0123456789abcdef").status_code == 404
    assert api.get("/api/calibrations/not-a-job").status_code == 422
    with server.client(token=None) as anonymous:
        assert anonymous.post(f"/api/flights/{flight_id}/calibrate", json={"fit": ["C_d"]}).status_code == 401
    assert len(server.app.state.calibrations._jobs) == before


def test_a_flight_without_thrusts_is_refused_naming_it(server, api):
    engine = server.app.state.engine
    with engine.begin() as conn:
        bare = conn.execute(sa.insert(Flight).values(status="completed", source="mavlink", config={},
                                                     gains={})).inserted_primary_key[0]
        conn.execute(samples.insert(), [{"flight_id": bare, "seq": i, "t_s": i * 0.02, "height_m": 3.0}
                                        for i in range(500)])
    r = api.post(f"/api/flights/{bare}/calibrate", json={"fit": ["C_d"]})
    assert r.status_code == 422 and "flight_id" in _detail(r), r.text


def test_bad_presets_are_refused_naming_the_field_and_nothing_is_written(server, api):
    folder = server.settings.data_dir / "presets"
    files = sorted(folder.glob("*")) if folder.exists() else []
    for body, code, named in (
            ({"name": "has space", "params": {}}, 422, "name"),
            ({"name": "../up", "params": {}}, 422, "name"),
            ({"name": "x" * 65, "params": {}}, 422, "name"),
            ({"name": "", "params": {}}, 422, "name"),
            ({"params": {}}, 422, "name"),
            ({"name": "ok", "params": {"C_dd": 1.0}}, 422, "params.C_dd"),
            ({"name": "ok", "params": {"C_d": -1.0}}, 422, "params.C_d"),
            ({"name": "ok", "params": {"r_cg": [0, 0]}}, 422, "params.r_cg"),
            ({"name": "ok", "params": {"C_d": "big"}}, 422, "params"),
            ({"name": "ok", "params": {}, "base": "mk9"}, 422, "base"),
            ({"name": "mk2", "params": {"C_d": 0.7}}, 409, "name"),
            ({"name": "flight-2012-04-12", "params": {}}, 409, "name")):
        r = api.post("/api/presets", json=body)
        assert r.status_code == code and named in _detail(r), (body, r.text)
    assert (sorted(folder.glob("*")) if folder.exists() else []) == files
    with server.client(token=None) as anonymous:
        assert anonymous.post("/api/presets", json={"name": "ok", "params": {}}).status_code == 401
    r = api.post("/api/session", json={"source": "sim", "preset": "not-saved"})
    assert r.status_code == 422 and "preset" in _detail(r)


def test_a_saved_preset_is_replaced_whole_and_a_broken_file_is_listed_as_a_problem(server, api):
    assert api.post("/api/presets", json={"name": "twice", "params": {"C_d": 0.6, "m11": 0.7}}).status_code == 201
    assert api.post("/api/presets", json={"name": "twice", "params": {"k_omega": 5},
                                          "base": "flight-2012-04-15"}).status_code == 201
    listed = {p["name"]: p for p in api.get("/api/presets").json()["presets"]}
    assert listed["twice"]["params"] == {"k_omega": 5} and listed["twice"]["base"] == "flight-2012-04-15"
    (server.settings.data_dir / "presets" / "broken.json").write_text("{not json")
    doc = api.get("/api/presets").json()
    assert "broken" not in {p["name"] for p in doc["presets"]} and "line 1" in doc["problems"]["broken"]
    r = api.post("/api/session", json={"source": "sim", "preset": "broken"})
    assert r.status_code == 422 and "preset" in _detail(r) and "broken.json" in _detail(r)
    assert api.get("/api/session").json()["active"] is False
    r = api.post("/api/session", json={"source": "sim", "preset": "twice", "params": {"k_omega": 4}})
    assert r.status_code == 201, r.text
    try:
        params = server.app.state.runtime.current().source.flight.params
        assert params.k_omega == 4 and params.mass == pytest.approx(6.090)  # the request's on the base's
    finally:
        api.delete("/api/session")


def test_one_calibration_runs_at_a_time(server, api, flight_id):
    first = api.post(f"/api/flights/{flight_id}/calibrate", json={"fit": ["C_d"]})
    assert first.status_code == 202, first.text
    second = api.post(f"/api/flights/{flight_id}/calibrate", json={"fit": ["C_d"]})
    if api.get(f"/api/calibrations/{first.json()['job']}").json()["state"] == "running":
        assert second.status_code == 409 and "running" in _detail(second)  # it ran when the second came
    assert wait_for_job(api, first.json()["job"])["state"] == "done"
    if second.status_code == 202:
        wait_for_job(api, second.json()["job"])


def test_a_job_the_identification_refuses_fails_in_one_line_and_a_stopping_server_ends_its_job():
    jobs = Calibrations()
    job = jobs.start(1, {"t_s": np.arange(0.0, 20.0, 0.02)}, ["C_d"], "mk2", None, None)
    wait_until(lambda: job.state != "running", CALIBRATION_S, "the job to fail")
    assert job.state == "failed" and job.result is None
    assert job.error.startswith("log: no thrust columns") and "\n" not in job.error
    assert not (job.folder / "log.npz").exists()

    columns = {name: np.asarray(values) for name, values in _speed_steps_columns().items()}
    running = jobs.start(2, columns, ["C_d", "m22", "k_omega"], "mk2", None, None)
    assert jobs.running() is not None
    jobs.close()
    wait_until(lambda: running.state != "running", 30, "the stopped server's job to end")
    assert running.state == "failed" and running.error == "the server stopped"
    wait_until(lambda: not running.folder.exists(), 10, "its folder removed")
    assert jobs.get(running.id) is None and jobs.running() == "the server is stopping"


def _speed_steps_columns() -> dict:
    values, _, _ = run(parse_scenario(SPEED_STEPS))
    return {name: values[:, j] for j, name in enumerate(NUMERIC_COLUMNS)}
