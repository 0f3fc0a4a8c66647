"""Several ground stations on one database (real servers, real processes): each sees the others'
flights and missions; a vehicle's session belongs to one station at a time, a second one answers
409 naming the holder, and the vehicle is free again once the holder stops or is killed (-9).

PostgreSQL is the shared station's database; the same holds for processes sharing an SQLite file."""

from __future__ import annotations

import os
import signal

import httpx
import pytest

from tests.waiting import wait_until

from .conftest import AUTH, LiveServer
from .test_crash import serve

pytestmark = pytest.mark.backends("sqlite", "postgresql")
SQUARE = [[0.0, 0.0, -4.0], [30.0, 0.0, -4.0], [30.0, 30.0, -5.0]]


def _flying(api: httpx.Client) -> int:
    """Start the simulator; its flight's id once it has samples stored."""
    r = api.post("/api/session", json={"source": "sim"})
    assert r.status_code == 201, r.text
    flight_id = r.json()["flight_id"]
    wait_until(lambda: api.get(f"/api/flights/{flight_id}").json()["sample_count"] > 0, 20, "samples stored")
    return flight_id


def test_two_stations_share_flights_and_missions_and_take_turns_with_the_simulator(tmp_path, database_url):
    with (LiveServer(tmp_path / "a", db=database_url) as a, LiveServer(tmp_path / "b", db=database_url) as b,
          a.client() as api_a, b.client() as api_b):
        mission = api_a.post("/api/missions", json={"name": "shared", "waypoints": SQUARE}).json()["id"]
        assert any(m["id"] == mission and m["name"] == "shared" for m in api_b.get("/api/missions").json())

        flight_a = _flying(api_a)
        assert api_b.get(f"/api/flights/{flight_a}").json()["status"] == "active"
        busy = api_b.post("/api/session", json={"source": "sim"})
        assert busy.status_code == 409, busy.text
        detail = busy.json()["detail"]
        assert "'sim'" in detail and a.url in detail and f"pid {os.getpid()}" in detail, detail
        assert f"flight {flight_a}," in detail and "started by token 'admin'" in detail, detail
        assert not api_b.get("/api/session").json()["active"]
        assert api_b.delete(f"/api/flights/{flight_a}").status_code == 409  # flying, on the other station

        assert api_a.delete("/api/session").status_code == 200
        flight_b = _flying(api_b)  # free once the first stopped
        assert api_a.get(f"/api/flights/{flight_a}").json()["status"] == "completed"
        assert api_a.get(f"/api/flights/{flight_b}").json()["status"] == "active"
        again = api_a.post("/api/session", json={"source": "sim"})
        assert again.status_code == 409 and b.url in again.json()["detail"], again.text
        assert api_b.delete("/api/session").status_code == 200
        listed = {f["id"]: f["status"] for f in api_a.get("/api/flights").json()}
        assert listed[flight_a] == listed[flight_b] == "completed"


@pytest.mark.slow
def test_a_killed_holder_frees_the_vehicle_and_its_flight_ends_interrupted(tmp_path, database_url):
    with serve(tmp_path / "killed", database_url) as (proc, url), LiveServer(tmp_path / "b", db=database_url) as b, \
            b.client() as api_b:
        flight = _flying(httpx.Client(base_url=url, headers=AUTH, timeout=30))
        busy = api_b.post("/api/session", json={"source": "sim"})
        assert busy.status_code == 409 and f"pid {proc.pid}" in busy.json()["detail"], busy.text
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
        # the database notices the dead process (its connection closed): the lock goes with it
        started = wait_until(lambda: (r := api_b.post("/api/session", json={"source": "sim"})).status_code == 201
                             and r, 30, "the vehicle to be free after the kill")
        crashed = api_b.get(f"/api/flights/{flight}").json()
        assert crashed["status"] == "interrupted" and crashed["sample_count"] > 0, crashed
        assert api_b.get(f"/api/flights/{started.json()['flight_id']}").json()["status"] == "active"
        assert api_b.delete("/api/session").status_code == 200
