"""Apply the Alembic migrations (at start and by `airship-gs db upgrade`) and recover from a crash."""

from __future__ import annotations

import logging
import sqlite3
from datetime import timedelta

import sqlalchemy as sa
from alembic import command
from alembic.config import Config

from server.db.engine import is_sqlite
from server.db.locks import VehicleLocks, migration_lock
from server.db.models import Flight, samples
from server.settings import REPO_ROOT

log = logging.getLogger(__name__)

MIGRATIONS_DIR = REPO_ROOT / "migrations"


def alembic_config() -> Config:
    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS_DIR))
    return cfg


def upgrade(engine: sa.Engine) -> None:
    """Bring the database to the newest revision (one process at a time)."""
    cfg = alembic_config()
    with engine.connect() as conn, migration_lock(conn):  # env.py begins the transaction (foreign keys off first)
        cfg.attributes["connection"] = conn
        command.upgrade(cfg, "head")
    enable_space_reclaim(engine)


def enable_space_reclaim(engine: sa.Engine) -> None:
    """A database made before incremental auto-vacuum was on is rebuilt with it once (VACUUM), so
    that deleting a flight gives the disk back (`reclaim_space`). Without room for the copy it
    stays as it is: its free pages still serve later flights."""
    if not is_sqlite(engine):
        return
    with engine.connect() as conn:
        if conn.exec_driver_sql("PRAGMA auto_vacuum").scalar() != 0:
            return
    raw = engine.raw_connection()
    try:
        raw.driver_connection.executescript("PRAGMA auto_vacuum=INCREMENTAL; VACUUM;")
        log.info("database rebuilt with incremental auto-vacuum (once)")
    except sqlite3.OperationalError as exc:
        log.warning("database not rebuilt for incremental auto-vacuum: %s", exc)
    finally:
        raw.close()


def mark_interrupted(engine: sa.Engine) -> list[int]:
    """Flights left `active` by a crash become `interrupted`, ended at their last stored sample
    (at the log's last write; a flight from before that was recorded: its start plus its duration).
    A flight a live process flies (its vehicle locked, server/db/locks.py) stays active: at the
    start of a server, and whenever a session starts (a dead holder's flight ends then)."""
    with engine.connect() as conn:  # active first, then who flies: a flight started in between is claimed
        active = list(conn.scalars(sa.select(Flight.id).where(Flight.status == "active")))
    flying = VehicleLocks(engine).live_flights() if active else set()
    ids = []
    with engine.begin() as conn:
        for flight_id in (i for i in active if i not in flying):
            count, last_t = conn.execute(
                sa.select(sa.func.count(), sa.func.max(samples.c.t_s)).where(samples.c.flight_id == flight_id)
            ).one()
            started, written = conn.execute(
                sa.select(Flight.started_at, Flight.written_at).where(Flight.id == flight_id)).one()
            duration = float(last_t or 0.0)
            ended = conn.execute(sa.update(Flight).where(Flight.id == flight_id, Flight.status == "active").values(
                status="interrupted", sample_count=count, duration_s=duration,
                ended_at=written or started + timedelta(seconds=duration)))
            if ended.rowcount:  # not ended normally meanwhile
                ids.append(flight_id)
    return ids
