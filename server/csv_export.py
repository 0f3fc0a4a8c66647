"""A flight's samples as CSV, streamed from the database in constant memory.

Both backends give the same bytes: the formatter of `simulate --csv` (`telemetry.csvlog`: 10
significant digits, an empty cell for NULL, integers without ".0", text quoted when it must be),
fed `chunk_rows` rows at a time:
  - SQLite: rows fetched from the DBAPI cursor (`iter_csv_lines`); it keeps up with the sqlite3
    shell's own `.mode csv` export (bench/csv_export.py);
  - PostgreSQL: `COPY (SELECT ...) TO STDOUT (FORMAT BINARY)`, every column sent as a float8 (NULL
    as NaN, a text column as its value's number in the flight's distinct values), so each row has
    one fixed size and a block of them is a numpy array (`iter_csv_blocks`); it keeps up with
    `psql \\copy ... csv` (bench/csv_export_pg.py).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import numpy as np
import sqlalchemy as sa

from server.db.models import samples
from telemetry.columns import COLUMNS, TEXT_COLUMNS
from telemetry.csvlog import iter_csv_blocks, iter_csv_lines

CHUNK_ROWS = 2000
COPY_SIGNATURE = b"PGCOPY\n\xff\r\n\x00"  # then int32 flags, int32 header extension length, the extension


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


def in_window(query: sa.Select, flight_id: int, t_from: float | None, t_to: float | None) -> sa.Select:
    """`query` restricted to the flight's samples in `t_from` .. `t_to`."""
    query = query.where(samples.c.flight_id == flight_id)
    if t_from is not None:
        query = query.where(samples.c.t_s >= t_from)
    if t_to is not None:
        query = query.where(samples.c.t_s <= t_to)
    return query


def csv_query(flight_id: int, columns: Sequence[str], t_from: float | None = None,
              t_to: float | None = None) -> sa.Select:
    """The SELECT of `columns` of the flight's samples in `t_from` .. `t_to`, in time order."""
    return in_window(sa.select(*(samples.c[c] for c in columns)), flight_id, t_from, t_to).order_by(samples.c.seq)


def iter_flight_csv(engine: sa.Engine, flight_id: int, columns: Sequence[str] = COLUMNS,
                    t_from: float | None = None, t_to: float | None = None,
                    chunk_rows: int = CHUNK_ROWS) -> Iterator[str]:
    """The header line, then the samples `chunk_rows` lines per chunk."""
    if engine.dialect.name == "postgresql":
        yield from _iter_copy_csv(engine, flight_id, columns, t_from, t_to, chunk_rows)
        return
    with engine.connect() as conn:
        cursor = conn.execute(csv_query(flight_id, columns, t_from, t_to)).cursor  # the DBAPI cursor: no
        def rows() -> Iterator[tuple]:                                             # per-row result objects
            while chunk := cursor.fetchmany(chunk_rows):
                yield from chunk
        yield from iter_csv_lines(rows(), columns, chunk_rows)


def _iter_copy_csv(engine: sa.Engine, flight_id: int, columns: Sequence[str], t_from: float | None,
                   t_to: float | None, chunk_rows: int) -> Iterator[str]:
    """PostgreSQL: the binary COPY of the rows as float8 blocks, formatted block by block."""
    with engine.connect() as conn:
        texts = {c: [v for (v,) in conn.execute(in_window(sa.select(samples.c[c]).distinct(), flight_id, t_from, t_to))]
                 for c in columns if c in TEXT_COLUMNS}
        cells = [sa.func.array_position(sa.literal(texts[c], sa.ARRAY(sa.Text)), samples.c[c])
                 if c in texts else samples.c[c] for c in columns]
        query = csv_query(flight_id, columns, t_from, t_to).with_only_columns(
            *(sa.func.coalesce(sa.cast(cell, sa.Double), sa.literal("NaN", sa.Double)) for cell in cells))
        compiled = query.compile(dialect=engine.dialect)
        copy_sql = f"COPY ({compiled}) TO STDOUT (FORMAT BINARY)"
        with conn.connection.driver_connection.cursor() as cursor, cursor.copy(copy_sql, compiled.params) as copy:
            blocks = _float_blocks(copy, len(columns), chunk_rows)
            yield from iter_csv_blocks(((values, [_texts(texts[c], values[:, j]) for j, c in enumerate(columns)
                                                  if c in texts]) for values in blocks), columns)


def _texts(table: list[str | None], numbers: np.ndarray) -> list[str | None]:
    """A text column's values from their numbers in `table` (array_position counts from 1)."""
    return [table[i] for i in (numbers.astype(np.int64) - 1).tolist()]


def _float_blocks(copy: Iterator[memoryview], width: int, chunk_rows: int) -> Iterator[np.ndarray]:
    """Rows of `width` non-NULL float8 fields from a binary COPY stream, `chunk_rows` at a time
    (the last block shorter) as (n x width) native float arrays."""
    row_bytes = 2 + 12 * width  # int16 field count, then per field int32 length 8 and the value
    buffer = bytearray()
    header: int | None = None
    for data in copy:
        buffer += data
        if header is None:
            if len(buffer) < 19:
                continue
            if buffer[:11] != COPY_SIGNATURE:
                raise ValueError("not a PostgreSQL binary COPY stream")
            header = 19 + int.from_bytes(buffer[15:19], "big")
            del buffer[:header]
        while len(buffer) >= chunk_rows * row_bytes:
            yield _decode(buffer, chunk_rows, width, row_bytes)
            del buffer[:chunk_rows * row_bytes]
    if buffer[-2:] != b"\xff\xff" or (len(buffer) - 2) % row_bytes:
        raise ValueError("a binary COPY stream cut short")
    if rows := (len(buffer) - 2) // row_bytes:
        yield _decode(buffer, rows, width, row_bytes)


def _decode(buffer: bytearray, rows: int, width: int, row_bytes: int) -> np.ndarray:
    """The first `rows` rows of `buffer` as floats: the big-endian values at a stride, copied native."""
    fields = np.ndarray((rows, width), dtype=">f8", buffer=buffer, offset=6, strides=(row_bytes, 12))
    return fields.astype(np.float64)
