"""The CSV download gives the same bytes from PostgreSQL as from SQLite for the same flight: every
column, NULLs, integers, text that must be quoted or is not ASCII, a NULL mode, selections and time
windows, an empty window; in blocks of the chunk size asked for."""

from __future__ import annotations

import math

import pytest
import sqlalchemy as sa

from server.csv_export import iter_flight_csv
from server.db.engine import make_engine
from server.db.migrate import upgrade
from server.db.models import Flight, samples
from telemetry.columns import COLUMNS, NUMERIC_COLUMNS

MODES = ["idle", "waypoint", 'we"ird, mode', "virage à droite", None]


def _rows(n: int) -> list[dict]:
    rows = []
    for i in range(n):
        row = {c: (i * 0.02 if c == "t_s" else math.sin(i * 0.37 + k) * 10.0 ** (k % 9 - 4))
               for k, c in enumerate(NUMERIC_COLUMNS)}
        row.update({"seq": i, "mode": MODES[i // 7 % len(MODES)], "wp_index": i % 5 - 1, "gps_sats": None,
                    "xtrack_m": None if i % 3 else -2.0 / 3.0, "height_m": 1e-300 if i == 5 else 123456789012.0 * i,
                    "roll_deg": math.nan if i == 9 else -0.0})
        rows.append(row)
    return rows


@pytest.fixture(scope="module")
def engines(tmp_path_factory, postgres):
    rows = _rows(4321)
    made = {}
    for name, url in (("sqlite", f"sqlite:///{tmp_path_factory.mktemp('export')}/gs.sqlite3"),
                      ("postgresql", postgres.new_database())):
        engine = made[name] = make_engine(url)
        upgrade(engine)
        with engine.begin() as conn:
            for flight_id in (1, 2):  # the second flight is empty
                conn.execute(sa.insert(Flight).values(id=flight_id, status="completed", source="sim", config={},
                                                      gains={}, sample_count=0, duration_s=0.0))
            conn.execute(samples.insert().values(flight_id=1), rows)
    yield made
    for engine in made.values():
        engine.dispose()


@pytest.mark.parametrize("columns, t_from, t_to, chunk_rows", [
    (COLUMNS, None, None, 1000),
    (["mode", "t_s", "wp_index", "gps_sats", "roll_deg"], 10.0, 20.0, 64),
    (["height_m", "mode"], None, 3.0, 2000),
    (["t_s"], 1e6, None, 2000),  # nothing in the window: the header alone
])
def test_postgresql_gives_the_bytes_sqlite_gives(engines, columns, t_from, t_to, chunk_rows):
    sqlite, postgres = (list(iter_flight_csv(engines[b], 1, columns, t_from, t_to, chunk_rows))
                        for b in ("sqlite", "postgresql"))
    assert postgres == sqlite  # chunk by chunk
    assert len(sqlite) > 1 or t_from == 1e6
    if columns == COLUMNS:
        text = "".join(sqlite)
        assert '"we""ird, mode"' in text and "virage à droite" in text and len(sqlite) == 1 + 5


def test_an_empty_flight_is_its_header(engines):
    for engine in engines.values():
        assert list(iter_flight_csv(engine, 2)) == [",".join(COLUMNS) + "\n"]
