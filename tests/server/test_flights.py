"""Flights over REST: newest first, filters by status and date, delete (not while flying)."""

from __future__ import annotations

import sqlite3
from datetime import datetime, timedelta, timezone
from pathlib import Path

import numpy as np
import pytest
import sqlalchemy as sa

from server.db.engine import make_engine
from server.db.migrate import upgrade
from server.db.models import Event, Flight, samples
from tests.waiting import wait_until

pytestmark = pytest.mark.backends("sqlite", "postgresql")


def test_list_filters_and_delete(server, api):
    ids = []
    for _ in range(2):
        ids.append(api.post("/api/session", json={"source": "sim"}).json()["flight_id"])
        assert api.delete(f"/api/flights/{ids[-1]}").status_code == 409  # flying
        wait_until(lambda: api.get("/api/session").json()["samples"] > 0, 10, "a sample")
        api.delete("/api/session")
    listed = [f["id"] for f in api.get("/api/flights").json()]
    assert listed[:2] == ids[::-1]  # newest first
    assert {f["status"] for f in api.get("/api/flights", params={"status": "completed"}).json()} == {"completed"}
    started = datetime.fromisoformat(api.get(f"/api/flights/{ids[1]}").json()["started_at"])
    since = api.get("/api/flights", params={"since": started.isoformat()}).json()
    assert [f["id"] for f in since] == [ids[1]]
    until = api.get("/api/flights", params={"until": started.isoformat()}).json()
    assert ids[1] not in [f["id"] for f in until] and ids[0] in [f["id"] for f in until]
    future = (datetime.now(timezone.utc) + timedelta(days=1)).isoformat()
    assert api.get("/api/flights", params={"since": future}).json() == []
    assert api.get("/api/flights", params={"limit": 1}).json()[0]["id"] == ids[1]

    assert api.delete(f"/api/flights/{ids[0]}").status_code == 204
    assert api.get(f"/api/flights/{ids[0]}").status_code == 404
    engine = server.app.state.engine
    with engine.connect() as conn:  # samples and events went with it (foreign keys, cascade)
        assert conn.scalar(sa.select(sa.func.count()).where(samples.c.flight_id == ids[0])) == 0
        assert conn.scalar(sa.select(sa.func.count()).select_from(Event).where(Event.flight_id == ids[0])) == 0
        assert conn.scalar(sa.select(sa.func.count()).where(samples.c.flight_id == ids[1])) > 0


@pytest.mark.backends("sqlite")  # PostgreSQL's lock waits: test_postgres_flights.py
def test_a_locked_database_delays_the_log_and_loses_nothing(server, api):
    """Another connection holding the write lock past the 5 s busy timeout (a long delete, a
    backup): the writer writes its batch again once it can, and every sample reaches the file."""
    flight_id = api.post("/api/session", json={"source": "sim"}).json()["flight_id"]
    wait_until(lambda: api.get(f"/api/flights/{flight_id}").json()["sample_count"] > 0, 10,
               "the flight's first samples written")
    retries0 = api.get("/api/session").json()["db"]["lock_retries"]
    other = sqlite3.connect(server.app.state.engine.url.database, isolation_level=None)
    other.execute("BEGIN IMMEDIATE")
    try:
        locked = wait_until(lambda: (s := api.get("/api/session").json())["db"]["lock_retries"] > retries0 and s,
                            30, "the writer to find the database locked past its busy timeout")
    finally:
        other.execute("ROLLBACK")
        other.close()
    db = wait_until(lambda: (d := api.get("/api/session").json()["db"])["pending_batches"] == 0 and d,
                    30, "the writer to catch up once unlocked")
    assert db["lock_retries"] > retries0 and db["errors"] == 0
    api.delete("/api/session")
    flight = api.get(f"/api/flights/{flight_id}").json()
    rows = api.get(f"/api/flights/{flight_id}/log.csv", params={"columns": "t_s"}).text.splitlines()[1:]
    assert flight["sample_count"] == len(rows) >= locked["samples"]  # with those made while it was locked
    assert np.allclose(np.diff([float(t) for t in rows]), 0.02, rtol=0, atol=1e-9)  # every tick, none lost


@pytest.mark.backends("sqlite")  # PostgreSQL's (auto)vacuum reuses the space: its own business
def test_deleting_a_flight_gives_its_disk_space_back(server, api):
    engine = server.app.state.engine
    path = Path(engine.url.database)
    with engine.begin() as conn:  # a long flight: 40,000 samples
        flight_id = conn.execute(sa.insert(Flight).values(
            status="completed", source="sim", config={}, gains={}, sample_count=40_000,
            duration_s=800.0)).inserted_primary_key[0]
        row = {c.name: 1.5 for c in samples.columns if c.name not in ("flight_id", "seq", "mode")}
        conn.execute(samples.insert(), [{**row, "flight_id": flight_id, "seq": i, "t_s": i * 0.02,
                                         "mode": "waypoint"} for i in range(40_000)])
    grown = path.stat().st_size + path.with_name(path.name + "-wal").stat().st_size
    assert api.delete(f"/api/flights/{flight_id}").status_code == 204
    wal = path.with_name(path.name + "-wal").stat().st_size
    assert path.stat().st_size + wal < grown - 10e6 and wal == 0  # the samples' pages and the WAL


def test_an_older_database_is_rebuilt_once_for_incremental_vacuum(tmp_path):
    path = tmp_path / "old.sqlite3"
    old = sqlite3.connect(path)  # as an earlier version made it: no auto-vacuum
    old.execute("CREATE TABLE t (x)")
    old.close()
    engine = make_engine(f"sqlite:///{path}")
    upgrade(engine)
    with engine.connect() as conn:
        assert conn.exec_driver_sql("PRAGMA auto_vacuum").scalar() == 2  # INCREMENTAL
        assert conn.exec_driver_sql("SELECT count(*) FROM flights").scalar() == 0
    engine.dispose()
