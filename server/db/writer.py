"""The one thread that writes a running flight to the database: sample batches, events, flight updates.

The 50 Hz loop never touches the database: it hands a `WriteBatch` over (a queue put) and goes on.
Batches are written in order, each in one transaction; the thread's CPU time is counted so the
logging cost can be measured (bench/logging_cost.py). A batch the database refuses because another
connection holds its lock (a long flight delete, a backup) is written again until it goes in, so a
busy database delays the log but loses nothing; other failures drop the batch and are counted.
"""

from __future__ import annotations

import itertools
import logging
import queue
import threading
import time
from concurrent.futures import Future
from dataclasses import dataclass, field
from typing import Any

import sqlalchemy as sa

from server.db.models import Event, Flight, samples

log = logging.getLogger(__name__)
LOCKED_RETRY_S = 0.25  # pause between attempts while the database stays locked (after its busy timeout)


@dataclass
class WriteBatch:
    flight_id: int
    samples: list[dict[str, Any]] = field(default_factory=list)  # flight-log columns + seq
    events: list[dict[str, Any]] = field(default_factory=list)  # Event columns
    flight: dict[str, Any] | None = None  # Flight columns to update


class SampleWriter:
    """Writes batches on its own thread; `submit` returns a Future resolved once committed."""

    def __init__(self, engine: sa.Engine) -> None:
        self.engine = engine
        self.cpu_s = 0.0
        self.rows_written = 0
        self.batches_written = 0
        self.errors = 0
        self.lock_retries = 0
        self._queue: queue.Queue[tuple[WriteBatch, Future] | None] = queue.Queue()
        self._thread = threading.Thread(target=self._run, name="sample-writer", daemon=True)
        self._thread.start()

    def submit(self, batch: WriteBatch) -> Future:
        fut: Future = Future()
        self._queue.put((batch, fut))
        return fut

    @property
    def pending(self) -> int:
        return self._queue.qsize()

    def close(self, timeout: float = 10.0) -> None:
        """Write what is queued, then stop the thread."""
        self._queue.put(None)
        self._thread.join(timeout)

    def _run(self) -> None:
        while (item := self._queue.get()) is not None:
            batch, fut = item
            started = time.thread_time()
            try:
                self._write_when_unlocked(batch)
            except Exception as exc:  # a failed write must not stop logging of the next batches
                log.exception("flight %d: a batch of %d samples was not written", batch.flight_id,
                              len(batch.samples))
                self.errors += 1
                fut.set_exception(exc)
            else:
                fut.set_result(len(batch.samples))
            self.cpu_s += time.thread_time() - started

    def _write_when_unlocked(self, batch: WriteBatch) -> None:
        for attempt in itertools.count():
            try:
                return self.write(batch)
            except sa.exc.OperationalError as exc:
                if not is_locked(exc):
                    raise
                if attempt == 0:
                    log.warning("flight %d: the database is locked; the log waits for it",
                                batch.flight_id)
                self.lock_retries += 1
                time.sleep(LOCKED_RETRY_S)

    def write(self, batch: WriteBatch) -> None:
        """Write one batch in one transaction."""
        with self.engine.begin() as conn:
            write_batch(conn, batch)
        self.rows_written += len(batch.samples)
        self.batches_written += 1


def write_batch(conn: sa.Connection, batch: WriteBatch) -> None:
    """One batch's rows on `conn`, in the caller's transaction (a live flight's batch, an import)."""
    if batch.samples:
        conn.execute(samples.insert().values(flight_id=batch.flight_id), batch.samples)
    if batch.events:
        conn.execute(sa.insert(Event), [{"flight_id": batch.flight_id, **e} for e in batch.events])
    if batch.flight:
        conn.execute(sa.update(Flight).where(Flight.id == batch.flight_id).values(**batch.flight))


def is_locked(exc: sa.exc.OperationalError) -> bool:
    """SQLite's "database is locked" / "database table is locked": another connection's transaction."""
    return "locked" in str(exc.orig)
