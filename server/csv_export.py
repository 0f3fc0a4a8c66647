"""A flight's samples as CSV, streamed from the database in constant memory.

The database formats each row: one `printf('%s,%s,...', ...)` (PostgreSQL: `format`) over the
selected columns, NULL as an empty cell, numbers as the database prints them (SQLite: 15 significant
digits, integers without a decimal point; the same text as its shell's `.mode csv`). Python only
joins the lines. This keeps up with the sqlite3 shell's own
`.mode csv` export (bench/csv_export.py); formatting the same rows in Python runs at a fraction of it.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import sqlalchemy as sa

from server.db.models import samples
from telemetry.columns import COLUMNS, TEXT_COLUMNS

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


def _cell(name: str) -> str:
    """The SQL of one cell (the names come from COLUMNS only)."""
    quoted = f'"{name}"'
    if name in TEXT_COLUMNS:  # quoted when it holds a separator or a quote (RFC 4180; modes never do)
        return (f"CASE WHEN {quoted} LIKE '%,%' OR {quoted} LIKE '%\"%' "
                f"THEN '\"' || replace({quoted}, '\"', '\"\"') || '\"' ELSE coalesce({quoted}, '') END")
    return quoted


def csv_query(flight_id: int, columns: Sequence[str], t_from: float | None = None,
              t_to: float | None = None, dialect: str = "sqlite") -> sa.Select:
    """The SELECT that yields one CSV line (without its newline) per sample, in time order."""
    function = "printf" if dialect == "sqlite" else "format"
    line = sa.literal_column(f"{function}('{','.join(['%s'] * len(columns))}', "
                             f"{', '.join(_cell(c) for c in columns)})")
    query = sa.select(line).select_from(samples).where(samples.c.flight_id == flight_id)
    if t_from is not None:
        query = query.where(samples.c.t_s >= t_from)
    if t_to is not None:
        query = query.where(samples.c.t_s <= t_to)
    return query.order_by(samples.c.seq)


def iter_flight_csv(engine: sa.Engine, flight_id: int, columns: Sequence[str] = COLUMNS,
                    t_from: float | None = None, t_to: float | None = None,
                    chunk_rows: int = CHUNK_ROWS) -> Iterator[str]:
    """The header line, then the samples `chunk_rows` lines per chunk."""
    yield ",".join(columns) + "\n"
    with engine.connect() as conn:
        cursor = conn.execute(csv_query(flight_id, columns, t_from, t_to, engine.dialect.name)).cursor  # the DBAPI cursor: no
        while rows := cursor.fetchmany(chunk_rows):                               # per-row result objects
            yield "\n".join([r[0] for r in rows]) + "\n"
