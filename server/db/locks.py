"""A vehicle's session belongs to one ground-station process at a time, among all the processes on
one database.

The lock lives as long as its holder: on PostgreSQL a session-level advisory lock held on a
connection of its own for the session's life (released on stop, and by PostgreSQL when the
process dies and its connection with it); on SQLite, whose processes all share one host, an
exclusive `flock` on a small file beside the database (released by the kernel likewise). The
`vehicle_locks` row names the holder (host, pid, address, token, start, flight) for the 409 a
second process answers; a crashed holder's row stays until the next holder overwrites it, and
counts for nothing once its lock is gone.

Migrations take an advisory lock of their own on PostgreSQL, so that processes starting together
apply them once.
"""

from __future__ import annotations

import fcntl
import hashlib
import logging
import os
import socket
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import IO

import sqlalchemy as sa
from sqlalchemy.orm import Session
from sqlalchemy.pool import NullPool

from server.db.models import VehicleLock, utcnow

log = logging.getLogger(__name__)
NAMESPACE = 0x41475331  # 'AGS1': the first key of airship-gs's advisory locks
MIGRATIONS_KEY = 0  # the second key while migrating; a vehicle's is its name's hash (never 0)


class VehicleBusy(Exception):
    """Another live process runs this vehicle's session (409); the message names it."""

    def __init__(self, vehicle: str, holder: VehicleLock | None) -> None:
        self.vehicle = vehicle
        self.holder = holder
        super().__init__(f"vehicle {vehicle!r} is in use by another ground station: {describe(holder)}")


def describe(holder: VehicleLock | None) -> str:
    """Who holds a vehicle, in one line."""
    if holder is None:
        return "a process that is starting its session now"
    where = f" at {holder.url}" if holder.url else ""
    flight = f", flight {holder.flight_id}" if holder.flight_id is not None else ""
    return (f"host {holder.host}, pid {holder.pid}{where}{flight}, since "
            f"{holder.started_at.isoformat(timespec='seconds')}, started by "
            + (f"token {holder.operator!r}" if holder.operator else "the server itself (serve --source)"))


def vehicle_key(vehicle: str) -> int:
    """The advisory lock's second key of `vehicle`: 31 bits of its SHA-256, never 0."""
    return int.from_bytes(hashlib.sha256(vehicle.encode()).digest()[:4], "big") % 0x7FFFFFFF + 1


def _is_postgres(engine: sa.Engine) -> bool:
    return engine.dialect.name == "postgresql"


@contextmanager
def migration_lock(conn: sa.Connection) -> Iterator[None]:
    """Migrations one process at a time (PostgreSQL; SQLite's writes are serialised anyway).
    `conn` must not be in a transaction; the lock outlasts the migrations' own."""
    if conn.dialect.name != "postgresql":
        yield
        return
    conn.execute(sa.select(sa.func.pg_advisory_lock(NAMESPACE, MIGRATIONS_KEY)))
    conn.commit()
    try:
        yield
    finally:
        conn.rollback()  # a failed migration leaves its transaction to end first
        conn.execute(sa.select(sa.func.pg_advisory_unlock(NAMESPACE, MIGRATIONS_KEY)))
        conn.commit()


@dataclass
class HeldLock:
    """A vehicle this process holds; `release` gives it up (also safe after a failed start)."""

    locks: VehicleLocks
    vehicle: str
    handle: sa.Connection | IO[bytes]  # the advisory lock's connection, or the locked file

    def set_flight(self, db: Session | sa.Connection, flight_id: int) -> None:
        """Name the flight in the holder's row, in the transaction that creates it (so that no
        process sees it active and unclaimed: `live_flights`)."""
        db.execute(sa.update(VehicleLock).where(*self.locks.own_row(self.vehicle)).values(flight_id=flight_id))

    def release(self) -> None:
        try:
            with self.locks.engine.begin() as conn:
                conn.execute(sa.delete(VehicleLock).where(*self.locks.own_row(self.vehicle)))
        except sa.exc.SQLAlchemyError as exc:  # the row counts for nothing once the lock is gone
            log.warning("vehicle %r: its holder's row stays: %s", self.vehicle, exc)
        finally:
            self.handle.close()  # the connection (not pooled: its locks go with it) or the file


class VehicleLocks:
    """The vehicle locks of the database behind `engine`."""

    def __init__(self, engine: sa.Engine) -> None:
        self.engine = engine
        self.host = socket.gethostname()
        self.pid = os.getpid()
        if _is_postgres(engine):  # lock connections of their own: closing one ends its locks
            self._lock_engine = sa.create_engine(engine.url, poolclass=NullPool)
        else:
            database = engine.url.database
            on_disk = database and database != ":memory:"
            self._folder = Path(database).parent if on_disk else Path(tempfile.mkdtemp(prefix="airship-gs-locks-"))
            self._stem = Path(database).name if on_disk else "memory"

    def own_row(self, vehicle: str) -> tuple[sa.ColumnElement[bool], ...]:
        return (VehicleLock.vehicle == vehicle, VehicleLock.host == self.host, VehicleLock.pid == self.pid)

    def acquire(self, vehicle: str, operator: str | None, url: str | None) -> HeldLock:
        """Take `vehicle` for this process and record who holds it; VehicleBusy naming the holder."""
        handle = self._take(vehicle)
        if handle is None:
            raise VehicleBusy(vehicle, self.holder(vehicle))
        try:
            with self.engine.begin() as conn:  # a dead holder's row is replaced
                conn.execute(sa.delete(VehicleLock).where(VehicleLock.vehicle == vehicle))
                conn.execute(sa.insert(VehicleLock).values(vehicle=vehicle, host=self.host, pid=self.pid, url=url,
                                                           operator=operator, started_at=utcnow()))
        except BaseException:
            handle.close()
            raise
        return HeldLock(self, vehicle, handle)

    def holder(self, vehicle: str) -> VehicleLock | None:
        with Session(self.engine) as db:
            return db.get(VehicleLock, vehicle)

    def live_flights(self) -> set[int]:
        """The flights whose sessions run now, in any process on this database."""
        with self.engine.connect() as conn:
            rows = conn.execute(sa.select(VehicleLock.vehicle, VehicleLock.flight_id)
                                .where(VehicleLock.flight_id.is_not(None))).all()
        return {flight_id for vehicle, flight_id in rows if self.is_held(vehicle)}

    def is_held(self, vehicle: str) -> bool:
        """Whether some live process (this one included) holds `vehicle`."""
        handle = self._take(vehicle)
        if handle is None:
            return True
        handle.close()
        return False

    def _take(self, vehicle: str) -> sa.Connection | IO[bytes] | None:
        """The lock's handle if it was free (now ours), None if someone holds it."""
        if _is_postgres(self.engine):
            conn = self._lock_engine.connect()
            try:
                taken = conn.scalar(sa.select(sa.func.pg_try_advisory_lock(NAMESPACE, vehicle_key(vehicle))))
                conn.commit()  # no transaction left open for the session's life; the lock stays
            except BaseException:
                conn.close()
                raise
            if not taken:
                conn.close()
                return None
            return conn
        file = open(self._folder / f"{self._stem}-vehicle-{vehicle_key(vehicle):08x}.lock", "ab")  # noqa: SIM115
        try:
            fcntl.flock(file, fcntl.LOCK_EX | fcntl.LOCK_NB)  # per open file: a second open in this process conflicts
        except BlockingIOError:
            file.close()
            return None
        return file
