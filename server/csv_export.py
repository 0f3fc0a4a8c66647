"""A flight's samples as CSV, streamed from the database in constant memory.

The rows are fetched `CHUNK_ROWS` at a time and written by `telemetry.csvlog.iter_csv_lines`, the
formatter `simulate --csv` uses (10 significant digits, an empty cell for NULL), so a live flight's
log and a headless one's compare line by line. It keeps up with the sqlite3 shell's own `.mode csv`
export (bench/csv_export.py).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import sqlalchemy as sa

from server.db.models import samples
from telemetry.columns import COLUMNS
from telemetry.csvlog import iter_csv_lines

CHUNK_ROWS = 2000


def parse_columns(spec: str | None) -> list[str]:
    """`columns=` of the CSV download: comma-separated flight-log names, in the order given; ValueError."""
    if not spec:
        return list(COLUMNS)
    names = [c.strip() for c in spec.split(",") if c.strip()]
    unknown = [c for c in names if c not in COLUMNS]
    if unknown:
        raise ValueError(f"columns: unknown column {unknown[0]!r} (see flight-log-columns.md)")
    if len(set(names)) != len(names):
        raise ValueError("columns: a column is named twice")
    return names or list(COLUMNS)


def csv_query(flight_id: int, columns: Sequence[str], t_from: float | None = None,
              t_to: float | None = None) -> sa.Select:
    """The SELECT of `columns` of the flight's samples in `t_from` .. `t_to`, in time order."""
    query = sa.select(*(samples.c[c] for c in columns)).where(samples.c.flight_id == flight_id)
    if t_from is not None:
        query = query.where(samples.c.t_s >= t_from)
    if t_to is not None:
        query = query.where(samples.c.t_s <= t_to)
    return query.order_by(samples.c.seq)


def iter_flight_csv(engine: sa.Engine, flight_id: int, columns: Sequence[str] = COLUMNS,
                    t_from: float | None = None, t_to: float | None = None,
                    chunk_rows: int = CHUNK_ROWS) -> Iterator[str]:
    """The header line, then the samples `chunk_rows` lines per chunk."""
    with engine.connect() as conn:
        cursor = conn.execute(csv_query(flight_id, columns, t_from, t_to)).cursor  # the DBAPI cursor: no
        def rows() -> Iterator[tuple]:                                             # per-row result objects
            while chunk := cursor.fetchmany(chunk_rows):
                yield from chunk
        yield from iter_csv_lines(rows(), columns, chunk_rows)
