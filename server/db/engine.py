"""Engine and sessions: SQLite gets WAL, foreign keys and a busy timeout on every connection."""

from __future__ import annotations

import re
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import sqlalchemy as sa
from sqlalchemy.engine import make_url
from sqlalchemy.orm import Session, sessionmaker

WAL_SIZE_LIMIT = 64 << 20  # a checkpointed WAL is cut back to this (a big delete may have grown it)


def _sqlite_pragmas(dbapi_connection, _record) -> None:
    cur = dbapi_connection.cursor()
    cur.execute("PRAGMA auto_vacuum=INCREMENTAL")  # takes effect in a new, empty database (or at VACUUM)
    cur.execute("PRAGMA journal_mode=WAL")
    cur.execute(f"PRAGMA journal_size_limit={WAL_SIZE_LIMIT}")
    cur.execute("PRAGMA foreign_keys=ON")
    cur.execute("PRAGMA synchronous=NORMAL")  # durable across a process crash (kill -9) in WAL mode
    cur.execute("PRAGMA busy_timeout=5000")
    cur.close()


def make_engine(url: str) -> sa.Engine:
    """An engine for `url`; a SQLite file's folder is created when missing."""
    parsed = make_url(url)
    if parsed.get_backend_name() == "sqlite":
        if parsed.database and parsed.database != ":memory:":
            Path(parsed.database).parent.mkdir(parents=True, exist_ok=True)
        engine = sa.create_engine(url, connect_args={"check_same_thread": False})
        sa.event.listen(engine, "connect", _sqlite_pragmas)
        return engine
    return sa.create_engine(url, pool_pre_ping=True)


def is_sqlite(engine: sa.Engine) -> bool:
    return engine.dialect.name == "sqlite"


@contextmanager
def foreign_keys_off(conn: sa.Connection) -> Iterator[None]:
    """Schema changes on `conn`, begun outside a transaction, with SQLite's foreign keys off, as
    SQLite prescribes for rebuilding a table: dropping the old table would otherwise delete the
    rows of other tables that refer to it (see `check_foreign_keys`)."""
    if conn.dialect.name != "sqlite":
        yield
        return
    if conn.in_transaction():  # the pragma would be a no-op, and committing here not ours to do
        raise RuntimeError("schema changes must begin outside a transaction")
    conn.exec_driver_sql("PRAGMA foreign_keys=OFF")
    conn.commit()
    try:
        yield
    finally:
        conn.exec_driver_sql("PRAGMA foreign_keys=ON")
        conn.commit()


def check_foreign_keys(conn: sa.Connection) -> None:
    """Refuse (before the commit) a schema change that left rows without their parent."""
    if conn.dialect.name == "sqlite" and (broken := conn.exec_driver_sql("PRAGMA foreign_key_check").all()):
        raise RuntimeError(f"rows left without their parent (table, rowid, parent, key): {broken[:5]}")


def reclaim_space(engine: sa.Engine) -> None:
    """Give the disk back after a delete: the free pages to the file system (incremental
    auto-vacuum) and the WAL cut to nothing. `executescript`, because Python's `execute` steps
    PRAGMA incremental_vacuum once, which frees a single page."""
    if not is_sqlite(engine):
        return
    raw = engine.raw_connection()
    try:
        raw.driver_connection.executescript("PRAGMA incremental_vacuum; PRAGMA wal_checkpoint(TRUNCATE);")
    finally:
        raw.close()


def url_problem(url: str) -> str | None:
    """Why SQLAlchemy cannot use `url` (malformed, or its driver not installed), or None."""
    try:
        sa.create_engine(url).dispose()
    except (sa.exc.ArgumentError, ImportError) as exc:
        return f"db: cannot use {without_password(url)!r}: {exc}"
    return None


def connection_problem(url: str) -> str | None:
    """Why the database server of `url` cannot be reached (unknown database, role, socket), in one
    line, or None; an SQLite file is made when missing, so only a server's URL is tried."""
    if make_url(url).get_backend_name() == "sqlite":
        return None
    engine = sa.create_engine(url, poolclass=sa.pool.NullPool)
    try:
        with engine.connect():
            return None
    except sa.exc.DBAPIError as exc:
        return database_problem(exc, url, "connect to")
    finally:
        engine.dispose()


DATABASE_ERRORS = (OSError, sa.exc.DBAPIError)
"""What opening a database raises when it cannot be used: the SQLite file's folder could not be
made (OSError), no database, role or socket there, or not one we may write (DBAPIError)."""


def database_problem(exc: OSError | sa.exc.DBAPIError, url: str, doing: str) -> str:
    """One line naming the database of `url` (without its password), what could not be done
    (`doing`: "open", "write", ...) and why."""
    reason = f"{exc.filename}: {exc.strerror}" if isinstance(exc, OSError) else " ".join(str(exc.orig).split())
    return f"db: cannot {doing} {without_password(url)}: {reason}"


def without_password(url: str) -> str:
    """`url` with the password of its user:password@ part written as ***."""
    return re.sub(r"(://[^:/@]*:)[^@]*@", r"\1***@", url)


def make_sessionmaker(engine: sa.Engine) -> sessionmaker[Session]:
    return sessionmaker(engine, expire_on_commit=False)
