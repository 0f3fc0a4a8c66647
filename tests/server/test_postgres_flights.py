"""A flight's log on PostgreSQL while another connection locks the samples table (a long delete, a
maintenance job): the writer waits for it, the 50 Hz loop does not, and every sample arrives."""

from __future__ import annotations

import numpy as np
import pytest
from sqlalchemy.engine import make_url

from tests.waiting import wait_until

pytestmark = pytest.mark.backends("postgresql")


def test_a_locked_samples_table_delays_the_log_and_loses_nothing(server, api, postgres):
    flight_id = api.post("/api/session", json={"source": "sim"}).json()["flight_id"]
    wait_until(lambda: api.get(f"/api/flights/{flight_id}").json()["sample_count"] > 0, 10,
               "the flight's first samples written")
    with postgres.connect(make_url(server.settings.db).database) as other, other.transaction():
        other.execute("LOCK TABLE samples IN EXCLUSIVE MODE")  # reads go on, writes wait
        held = wait_until(lambda: (s := api.get("/api/session").json())["db"]["pending_batches"] >= 3 and s,
                          30, "batches to queue up behind the lock")
        assert held["db"]["errors"] == 0
        ticks = held["samples"]
        wait_until(lambda: api.get("/api/session").json()["samples"] > ticks + 50, 10, "the loop to go on flying")
    db = wait_until(lambda: (d := api.get("/api/session").json()["db"])["pending_batches"] == 0 and d,
                    30, "the writer to catch up once unlocked")
    assert db["errors"] == 0
    api.delete("/api/session")
    flight = api.get(f"/api/flights/{flight_id}").json()
    rows = api.get(f"/api/flights/{flight_id}/log.csv", params={"columns": "t_s"}).text.splitlines()[1:]
    assert flight["sample_count"] == len(rows) >= ticks + 50  # with those made while it was locked
    assert np.allclose(np.diff([float(t) for t in rows]), 0.02, rtol=0, atol=1e-9)  # every tick, none lost
