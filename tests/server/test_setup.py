"""Settings, the operator token, CORS, the database set-up and the `serve` / `db upgrade` commands."""

from __future__ import annotations

import os
import sqlite3
import stat
import subprocess
import sys

import pytest
import sqlalchemy as sa
from alembic import command
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext

from server.auth import TOKEN_FILE, load_or_create_token, token_matches
from server.db.engine import make_engine
from server.db.migrate import alembic_config, mark_interrupted, upgrade
from server.db.models import Base, Event, Flight, Mission, samples
from server.settings import Settings
from tests.waiting import wait_until

from .conftest import LiveServer

CLI = [sys.executable, "-m", "cli.main"]


def test_settings_come_from_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("AIRSHIP_GS_PORT", "8123")
    monkeypatch.setenv("AIRSHIP_GS_DATA_DIR", str(tmp_path))
    monkeypatch.setenv("AIRSHIP_GS_ORIGIN_LAT_DEG", "43.77")
    monkeypatch.setenv("AIRSHIP_GS_ORIGIN_LON_DEG", "-79.50")
    s = Settings()
    assert s.port == 8123 and s.host == "127.0.0.1" and s.origin() == (43.77, -79.5, 0.0)
    assert s.database_url() == f"sqlite:///{tmp_path.as_posix()}/airship-gs.sqlite3"


def test_a_generated_token_is_stored_0600_and_reused_and_the_configured_one_wins(tmp_path):
    token, created = load_or_create_token(tmp_path, None)
    assert created and len(token) >= 24
    assert stat.S_IMODE(os.stat(tmp_path / TOKEN_FILE).st_mode) == 0o600
    assert load_or_create_token(tmp_path, None) == (token, False)
    assert load_or_create_token(tmp_path, "from-env") == ("from-env", False)


def test_an_empty_token_file_gets_a_new_token_and_an_empty_token_never_matches(tmp_path):
    """A crash between creating the file and writing it must not leave a blank token that an
    empty `?token=` would match."""
    (tmp_path / TOKEN_FILE).write_text("\n")
    token, created = load_or_create_token(tmp_path, None)
    assert created and len(token) >= 24 and (tmp_path / TOKEN_FILE).read_text().strip() == token
    assert stat.S_IMODE(os.stat(tmp_path / TOKEN_FILE).st_mode) == 0o600
    assert not token_matches("", "") and not token_matches(token, "") and token_matches(token, token)


def test_cors_allows_only_the_servers_own_origin(tmp_path):
    with LiveServer(tmp_path) as live, live.client() as api:
        own = api.options("/api/session", headers={"Origin": live.url, "Access-Control-Request-Method": "PUT"})
        assert own.headers.get("access-control-allow-origin") == live.url
        other = api.options("/api/session", headers={"Origin": "http://evil.example",
                                                      "Access-Control-Request-Method": "PUT"})
        assert "access-control-allow-origin" not in other.headers
        assert api.get("/docs").status_code == 200 and api.get("/openapi.json").json()["paths"]["/api/missions"]


def test_migrations_build_the_models_schema_with_wal_and_foreign_keys(tmp_path):
    engine = make_engine(f"sqlite:///{tmp_path}/gs.sqlite3")
    upgrade(engine)
    upgrade(engine)  # idempotent
    with engine.connect() as conn:
        assert compare_metadata(MigrationContext.configure(conn), Base.metadata) == []
        assert conn.exec_driver_sql("PRAGMA journal_mode").scalar() == "wal"
        assert conn.exec_driver_sql("PRAGMA foreign_keys").scalar() == 1
    engine.dispose()


def test_ids_are_not_given_out_again_and_a_database_of_revision_0002_keeps_its_flights(tmp_path):
    engine = make_engine(f"sqlite:///{tmp_path}/gs.sqlite3")
    cfg = alembic_config()
    with engine.connect() as conn:  # a database as the previous version left it
        cfg.attributes["connection"] = conn
        command.upgrade(cfg, "0002")
        mission = conn.execute(sa.insert(Mission).values(name="m", waypoints=[], guidance={})).inserted_primary_key[0]
        for flight_id in (1, 2):
            conn.execute(sa.insert(Flight).values(id=flight_id, status="completed", source="sim", config={},
                                                  gains={}, sample_count=50, duration_s=1.0, mission_id=mission))
            conn.execute(samples.insert(), [{"flight_id": flight_id, "seq": i, "t_s": i * 0.02} for i in range(50)])
            conn.execute(sa.insert(Event).values(flight_id=flight_id, t_s=0.0, kind="mode", data={}))
        conn.commit()
    upgrade(engine)
    with engine.begin() as conn:
        assert conn.exec_driver_sql("PRAGMA foreign_keys").scalar() == 1
        assert compare_metadata(MigrationContext.configure(conn), Base.metadata) == []
        assert conn.scalar(sa.select(sa.func.count()).select_from(samples)) == 100  # the rebuild kept them
        assert conn.scalar(sa.select(sa.func.count()).select_from(Event)) == 2
        assert set(conn.scalars(sa.select(Flight.mission_id))) == {mission}
        conn.execute(sa.delete(Flight).where(Flight.id == 2))  # the newest flight and mission deleted
        conn.execute(sa.delete(Mission))
        assert conn.scalar(sa.select(sa.func.count()).select_from(samples)) == 50  # cascades again
        new_flight = conn.execute(sa.insert(Flight).values(status="active", source="sim", config={}, gains={},
                                                           sample_count=0, duration_s=0.0)).inserted_primary_key[0]
        new_mission = conn.execute(sa.insert(Mission).values(name="n", waypoints=[], guidance={})).inserted_primary_key[0]
    assert (new_flight, new_mission) == (3, 2)
    engine.dispose()


@pytest.mark.backends("sqlite", "postgresql")
def test_flights_left_active_become_interrupted_at_start_and_keep_their_samples(database_url):
    engine = make_engine(database_url)
    upgrade(engine)
    with engine.begin() as conn:
        conn.execute(sa.insert(Flight).values(id=7, status="active", source="sim", config={}, gains={},
                                              sample_count=0, duration_s=0.0))
        conn.execute(samples.insert(), [{"flight_id": 7, "seq": i + 1, "t_s": i * 0.02, "mode": "idle"}
                                        for i in range(100)])
    assert mark_interrupted(engine) == [7]
    with engine.connect() as conn:
        flight = conn.execute(sa.select(Flight.status, Flight.sample_count, Flight.duration_s)).one()
    assert flight.status == "interrupted" and flight.sample_count == 100 and abs(flight.duration_s - 1.98) < 1e-9
    assert mark_interrupted(engine) == []
    engine.dispose()


def test_db_upgrade_command(tmp_path):
    db = tmp_path / "up.sqlite3"
    out = subprocess.run([*CLI, "db", "upgrade", "--db", f"sqlite:///{db}"], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0 and "up to date" in out.stdout, out.stderr
    tables = {r[0] for r in sqlite3.connect(db).execute("SELECT name FROM sqlite_master WHERE type='table'")}
    bad = subprocess.run([*CLI, "db", "upgrade", "--db", "not a url"], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1 and "db:" in bad.stderr
    assert {"missions", "flights", "samples", "events", "alembic_version"} <= tables


def test_serve_refuses_bad_flags_with_one_line_and_status_2(tmp_path):
    for flags, named in ((["--port", "99999"], "port"), (["--source", "carrier-pigeon"], "source"),
                         (["--db", "not a url"], "db")):
        out = subprocess.run([*CLI, "serve", "--data-dir", str(tmp_path), *flags], capture_output=True,
                             text=True, timeout=120)
        assert out.returncode == 2, out
        lines = out.stderr.strip().splitlines()
        assert len(lines) == 1 and named in lines[0]


def test_start_up_objects_are_kept_out_of_the_collectors_full_passes(tmp_path):
    """A full pass over them took 120-145 ms and stalled the 50 Hz loop (a soak test's 152 ms)."""
    import gc

    with LiveServer(tmp_path):  # it returns once warmed up
        assert wait_until(lambda: gc.get_freeze_count() > 100_000, 10, "start-up's objects to be frozen")
