"""The CSV download: header, every value back exactly enough, blanks, selection, time range."""

from __future__ import annotations

import csv
import io
import math

import pytest
import sqlalchemy as sa

from server.csv_export import iter_flight_csv, parse_columns
from server.db.engine import make_engine
from server.db.migrate import upgrade
from server.db.models import Flight, samples
from telemetry.columns import COLUMNS, INTEGER_COLUMNS, NUMERIC_COLUMNS
from telemetry.csvlog import CsvLogWriter

pytestmark = pytest.mark.backends("sqlite", "postgresql")


@pytest.fixture
def engine(database_url):
    engine = make_engine(database_url)
    upgrade(engine)
    rows = []
    for i in range(5000):
        row = {c: (i * 0.02 if c == "t_s" else 1e-7 * i - 3.0 / (i + 7)) for c in NUMERIC_COLUMNS}
        row.update({"seq": i + 1, "mode": "waypoint" if i % 2 else 'we"ird, mode', "wp_index": i % 7,
                    "gps_sats": None, "xtrack_m": None if i % 3 else 2.0 / 3.0})
        rows.append(row)
    with engine.begin() as conn:
        conn.execute(sa.insert(Flight).values(id=1, status="completed", source="sim", config={}, gains={},
                                              sample_count=len(rows), duration_s=99.98))
        conn.execute(samples.insert().values(flight_id=1), rows)
    yield engine, rows
    engine.dispose()


def _parse(text: str) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(text)))


def test_the_download_is_what_simulate_writes_with_blanks_ints_and_quoted_text(engine):
    engine, rows = engine
    chunks = list(iter_flight_csv(engine, 1, chunk_rows=1000))
    assert chunks[0] == ",".join(COLUMNS) + "\n" and len(chunks) == 6  # header + 5 chunks of 1000
    text = "".join(chunks)
    written = io.BytesIO()
    writer = CsvLogWriter(written)
    for row in rows:
        writer.write_row({c: row[c] for c in COLUMNS})
    assert text == written.getvalue().decode()  # line by line the text of `simulate --csv`
    parsed = _parse(text)
    assert len(parsed) == len(rows)
    for got, want in zip(parsed, rows):
        assert got["mode"] == want["mode"]
        assert got["gps_sats"] == ""
        assert got["wp_index"] == str(want["wp_index"])  # an integer, no ".0"
        assert got["xtrack_m"] == ("" if want["xtrack_m"] is None else "0.6666666667")
        for c in NUMERIC_COLUMNS:
            if want[c] is not None and c not in INTEGER_COLUMNS:
                assert math.isclose(float(got[c]), want[c], rel_tol=5e-10, abs_tol=1e-300)  # 10 digits


def test_column_selection_and_time_range(engine):
    engine, _ = engine
    parsed = _parse("".join(iter_flight_csv(engine, 1, ["height_m", "t_s"], t_from=10.0, t_to=20.0)))
    assert list(parsed[0]) == ["height_m", "t_s"]
    assert float(parsed[0]["t_s"]) == 10.0 and float(parsed[-1]["t_s"]) == 20.0 and len(parsed) == 501


def test_column_names_are_checked():
    assert parse_columns(None) == list(COLUMNS) and parse_columns("t_s, mode") == ["t_s", "mode"]
    for bad, message in (("t_s,DROP TABLE", "unknown column"), ("t_s,t_s", "twice")):
        with pytest.raises(ValueError, match=message):
            parse_columns(bad)
