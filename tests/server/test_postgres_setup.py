"""The schema on PostgreSQL: the migrations build the models' schema (SQLite's table rebuilds
skipped), once when several processes start together; `airship-gs db upgrade --db postgresql+psycopg://`;
crash recovery; the vehicle locks of one database, in this process and between processes."""

from __future__ import annotations

import subprocess
import sys

import pytest
import sqlalchemy as sa
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy.engine import make_url

from server.db.engine import make_engine
from server.db.locks import MIGRATIONS_KEY, NAMESPACE, VehicleBusy, VehicleLocks
from server.db.migrate import alembic_config, mark_interrupted, upgrade
from server.db.models import Base, Flight
from tests.waiting import wait_until

CLI = [sys.executable, "-m", "cli.main"]


def test_migrations_run_one_process_at_a_time_and_build_the_models_schema(postgres):
    """A process migrating holds the migrations' advisory lock: another one waits for it, then finds
    nothing left to do (here the test holds it, and a `db upgrade` waits)."""
    url = postgres.new_database()
    with postgres.connect(make_url(url).database) as holder:
        holder.execute("SELECT pg_advisory_lock(%s, %s)", (NAMESPACE, MIGRATIONS_KEY))
        proc = subprocess.Popen([*CLI, "db", "upgrade", "--db", url], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True)
        wait_until(lambda: holder.execute("SELECT count(*) FROM pg_locks WHERE locktype = 'advisory' AND NOT granted"
                                          ).fetchone()[0] == 1, 60, "the upgrade to wait for the migrations' lock")
        assert proc.poll() is None and holder.execute("SELECT to_regclass('alembic_version')").fetchone()[0] is None
        holder.execute("SELECT pg_advisory_unlock(%s, %s)", (NAMESPACE, MIGRATIONS_KEY))
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0 and "up to date" in out, err
    engine = make_engine(url)
    upgrade(engine)  # idempotent
    with engine.connect() as conn:
        assert compare_metadata(MigrationContext.configure(conn), Base.metadata) == []
        head = ScriptDirectory.from_config(alembic_config()).get_current_head()
        assert conn.scalar(sa.text("SELECT version_num FROM alembic_version")) == head
        assert conn.scalar(sa.text("SELECT count(*) FROM pg_locks WHERE locktype = 'advisory'")) == 0
    engine.dispose()


def test_db_upgrade_and_serve_on_postgresql_urls(postgres):
    url = postgres.new_database()
    out = subprocess.run([*CLI, "db", "upgrade", "--db", url], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and "up to date" in out.stdout, out.stderr
    with postgres.connect(make_url(url).database) as conn:
        tables = {r[0] for r in conn.execute("SELECT tablename FROM pg_tables WHERE schemaname = 'public'")}
    assert {"missions", "flights", "samples", "events", "tokens", "vehicle_locks", "alembic_version"} <= tables
    missing = url.replace("/gs_", "/no_such_")
    bad = subprocess.run([*CLI, "db", "upgrade", "--db", missing], capture_output=True, text=True, timeout=120)
    refused = subprocess.run([*CLI, "serve", "--port", "0", "--db", missing], capture_output=True, text=True,
                             timeout=120)
    for out in (bad, refused):  # one line naming the database, nothing made
        assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1, out.stderr
        assert "no_such_" in out.stderr and "does not exist" in out.stderr, out.stderr


@pytest.mark.backends("sqlite", "postgresql")
def test_a_vehicle_is_held_once_and_its_flight_is_not_interrupted_while_held(database_url):
    engine = make_engine(database_url)
    upgrade(engine)
    locks, other = VehicleLocks(engine), VehicleLocks(engine)  # two stations (here: in one process)
    held = locks.acquire("sim", "alice", "http://127.0.0.1:1")
    with pytest.raises(VehicleBusy, match=r"'sim' is in use .* at http://127\.0\.0\.1:1, since .* token 'alice'"):
        other.acquire("sim", "bob", None)
    other.acquire("mavlink udpin:0.0.0.0:14550", "bob", None).release()  # another vehicle is free
    with engine.begin() as conn:
        flight_id = conn.execute(sa.insert(Flight).values(status="active", source="sim", config={}, gains={},
                                                          sample_count=0, duration_s=0.0)).inserted_primary_key[0]
        held.set_flight(conn, flight_id)
    assert other.live_flights() == {flight_id} and mark_interrupted(engine) == []
    held.release()
    assert other.live_flights() == set() and other.holder("sim") is None
    assert mark_interrupted(engine) == [flight_id]  # left active without a holder: a crash
    other.acquire("sim", "bob", None).release()
    engine.dispose()
