"""GET /api/flights/{id}/samples: windows of stored samples as columns, decimated by min/max per bucket."""

from __future__ import annotations

import csv
import io
import math
import time

import pytest
import sqlalchemy as sa

from server.db.models import Flight, samples
from tests.waiting import wait_until

pytestmark = pytest.mark.backends("sqlite", "postgresql")

HOUR_TICKS = 3600 * 50


def _long_flight(engine, ticks: int = HOUR_TICKS) -> tuple[int, dict]:
    """A stored one-hour 50 Hz flight: a slow sine in height_m, one-tick spikes in roll_deg."""
    spikes = {12_345: 40.0, 100_001: -35.0, 177_777: 25.0}
    with engine.begin() as conn:
        flight_id = conn.execute(sa.insert(Flight).values(
            status="completed", source="sim", config={}, gains={}, sample_count=ticks,
            duration_s=ticks * 0.02)).inserted_primary_key[0]
        rows = [{"flight_id": flight_id, "seq": i, "t_s": i * 0.02, "mode": "waypoint" if i > 1000 else "hover",
                 "height_m": 10 + math.sin(i * 0.02 / 60), "roll_deg": spikes.get(i, 0.5)} for i in range(ticks)]
        for k in range(0, ticks, 20_000):
            conn.execute(samples.insert(), rows[k:k + 20_000])
    return flight_id, spikes


def test_a_short_window_is_the_stored_samples_as_they_are(server, api, sim):
    flight_id = sim["flight_id"]
    wait_until(lambda: api.get(f"/api/flights/{flight_id}").json()["sample_count"] >= 100, 20, "100 samples stored")
    api.delete("/api/session")
    text = api.get(f"/api/flights/{flight_id}/log.csv", params={"columns": "t_s,mode,height_m,thrust1_n"}).text
    stored = list(csv.DictReader(io.StringIO(text)))
    t_from, t_to = float(stored[10]["t_s"]), float(stored[60]["t_s"])
    r = api.get(f"/api/flights/{flight_id}/samples",
                params={"t_from": t_from, "t_to": t_to, "columns": "height_m,mode,thrust1_n"})
    assert r.status_code == 200, r.text
    doc = r.json()
    assert doc["columns"] == ["t_s", "height_m", "mode", "thrust1_n"] and not doc["decimated"]
    assert doc["count"] == 51 == len(doc["data"]["t_s"])
    for i, row in enumerate(stored[10:61]):
        assert math.isclose(doc["data"]["t_s"][i], float(row["t_s"]), abs_tol=1e-9)
        assert math.isclose(doc["data"]["height_m"][i], float(row["height_m"]), rel_tol=1e-9)
        assert doc["data"]["mode"][i] == row["mode"]
    whole = api.get(f"/api/flights/{flight_id}/samples").json()  # every column, the whole flight
    assert whole["count"] == len(stored) and set(whole["columns"]) >= {"north_m", "xtrack_m", "wp_index"}


def test_bad_requests_are_422_and_an_unknown_flight_404(api):
    assert api.get("/api/flights/999999/samples").status_code == 404
    assert api.get("/api/flights/1/samples", params={"columns": "nope"}).status_code == 422
    assert api.get("/api/flights/1/samples", params={"t_from": 5, "t_to": 1}).status_code == 422
    assert api.get("/api/flights/1/samples", params={"max_points": 1}).status_code == 422


def test_an_hour_at_50_hz_scrubs_in_windows_and_keeps_its_peaks(server, api):
    flight_id, spikes = _long_flight(server.app.state.engine)
    started = time.perf_counter()
    r = api.get(f"/api/flights/{flight_id}/samples", params={"columns": "roll_deg,height_m,mode", "max_points": 1000})
    whole_s = time.perf_counter() - started
    doc = r.json()
    assert doc["decimated"] and doc["count"] == HOUR_TICKS
    data = doc["data"]
    assert len(data["t_s"]) <= 1000 and math.isclose(doc["bucket_s"], (HOUR_TICKS - 1) * 0.02 / 500)
    assert max(data["roll_deg"]) == 40.0 and min(data["roll_deg"]) == -35.0  # one-tick peaks kept
    assert 25.0 in data["roll_deg"]
    assert math.isclose(max(data["height_m"]), 11.0, abs_tol=1e-6) and math.isclose(min(data["height_m"]), 9.0, abs_tol=1e-6)
    assert data["t_s"] == sorted(data["t_s"]) and data["t_s"][0] == 0.0 and data["t_s"][-1] == (HOUR_TICKS - 1) * 0.02
    assert set(data["mode"]) == {"hover", "waypoint"}
    assert whole_s < 5, f"the whole hour took {whole_s:.2f} s"
    # a 60 s window around a spike: at full rate, as stored
    t_spike = 100_001 * 0.02
    window = api.get(f"/api/flights/{flight_id}/samples", params={
        "t_from": t_spike - 30, "t_to": t_spike + 30, "columns": "roll_deg", "max_points": 5000}).json()
    assert not window["decimated"] and window["count"] == len(window["data"]["t_s"]) in (3000, 3001)
    assert window["data"]["roll_deg"].count(-35.0) == 1 and window["data"]["roll_deg"].count(0.5) == window["count"] - 1
    assert spikes  # the fixture's spikes are all found above


def test_mission_metrics_of_a_stored_flight(server, api):
    """Time, the cross-track error after the first wayline is captured (largest, RMS), energy (N s)."""
    with server.app.state.engine.begin() as conn:
        flight_id = conn.execute(sa.insert(Flight).values(
            status="completed", source="sim", config={}, gains={}, sample_count=1000, duration_s=20.0)).inserted_primary_key[0]
        conn.execute(samples.insert(), [{
            "flight_id": flight_id, "seq": i, "t_s": i * 0.02, "mode": "waypoint", "thrust1_cmd_n": 2.0,
            "wp_index": 0 if i < 200 else 1, "vtrack_m": 0.0,
            "xtrack_m": 5.0 if i < 300 else 0.5 if i < 600 else -0.8} for i in range(1000)])
    m = api.get(f"/api/flights/{flight_id}/metrics").json()
    assert m["samples"] == 1000 and math.isclose(m["time_s"], 999 * 0.02)
    assert math.isclose(m["first_waypoint_s"], 4.0) and math.isclose(m["captured_at_s"], 6.0)  # the 5 m before were not on the line yet
    assert math.isclose(m["xtrack_max_m"], 0.8) and math.isclose(m["xtrack_rms_m"], math.sqrt((300 * 0.25 + 400 * 0.64) / 700))
    assert math.isclose(m["energy_ns"], 2.0 * 999 * 0.02)
    assert api.get("/api/flights/999999/metrics").status_code == 404
