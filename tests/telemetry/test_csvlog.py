"""CSV flight logs: header and column order, number formatting (%.10g), blanks, integers,
text quoting, block/row/stream writers agreeing byte for byte, and the reader."""

from __future__ import annotations

import csv
import io
import math

import numpy as np
import pytest

from telemetry.columns import COLUMNS, INTEGER_COLUMNS
from telemetry.csvlog import CsvLogWriter, iter_csv_lines, read_csv, write_csv

NUMERIC = [c for c in COLUMNS if c != "mode"]


def _sample_columns(n: int, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    cols = {c: rng.standard_normal(n) * 10.0 ** rng.integers(-6, 8) for c in NUMERIC}
    cols["t_s"] = np.arange(n) * 0.02
    cols["wp_index"] = np.where(np.arange(n) % 3 == 0, np.nan, np.arange(n) % 5)
    cols["gps_sats"] = np.full(n, np.nan)
    cols["xtrack_m"][::4] = np.nan
    return cols


def _block_bytes(cols, modes, extra=()) -> bytes:
    buf = io.BytesIO()
    CsvLogWriter(buf, extra).write_block(cols, modes)
    return buf.getvalue()


def test_header_is_the_column_list_then_extras():
    text = _block_bytes({}, [], extra=("rho_kgm3",)).decode()
    assert text == ",".join(COLUMNS) + ",rho_kgm3\n"


@pytest.mark.parametrize("value", [
    0.1, 1.0, -2.5, 123456.789, 1234567890.0, 12345678901.0, 0.0001, 0.00001234, 1e-300,
    5e-324, 1.7976931348623157e308, -9.99999999951, 9999999999.5, 0.30000000000000004,
    6.02214076e23, 100.0, 1e22, 1e-22, 2.0 ** 52,
])
def test_numbers_are_written_like_printf_10g(value):
    row = _block_bytes({"t_s": np.array([value])}, ["idle"]).decode().splitlines()[1]
    assert row.split(",")[0] == "%.10g" % value


def test_random_numbers_match_printf_10g_exactly():
    rng = np.random.default_rng(3)
    values = rng.standard_normal(20_000) * 10.0 ** rng.integers(-40, 40, 20_000)
    cols = {"t_s": values}
    lines = _block_bytes(cols, ["idle"] * len(values)).decode().splitlines()[1:]
    assert [line.split(",")[0] for line in lines] == ["%.10g" % v for v in values]


def test_blanks_ints_zero_and_infinity():
    cols = {"t_s": np.array([0.0, -0.0, np.inf, -np.inf]),
            "wp_index": np.array([3.0, np.nan, 0.0, 12.0]),
            "gps_sats": np.array([np.nan, 7.0, np.nan, 9.0])}
    rows = list(csv.DictReader(io.StringIO(_block_bytes(cols, ["a", "b", "c", "d"]).decode())))
    assert [r["t_s"] for r in rows] == ["0", "0", "inf", "-inf"]
    assert [r["wp_index"] for r in rows] == ["3", "", "0", "12"]
    assert [r["gps_sats"] for r in rows] == ["", "7", "", "9"]
    assert [r["mode"] for r in rows] == ["a", "b", "c", "d"]
    assert all(r["north_m"] == "" for r in rows)  # a column not given is not known


def test_text_needing_quotes_is_quoted():
    modes = ['odd, "mode"', "line\nbreak", "plain"]
    data = _block_bytes({"t_s": np.arange(3.0)}, modes).decode()
    rows = list(csv.DictReader(io.StringIO(data)))
    assert [r["mode"] for r in rows] == modes


def test_block_row_array_and_stream_writers_agree_byte_for_byte(tmp_path):
    n = 300
    cols = _sample_columns(n)
    modes = ["closed_loop"] * 100 + ["waypoint"] * 150 + ["frozen"] * 50
    block = _block_bytes(cols, modes)

    rows_buf = io.BytesIO()
    writer = CsvLogWriter(rows_buf)
    samples = []
    for i in range(n):
        sample = {c: (None if math.isnan(cols[c][i]) else float(cols[c][i])) for c in cols}
        sample["mode"] = modes[i]
        samples.append(sample)
        writer.write_row(sample)
    assert writer.rows_written == n
    assert rows_buf.getvalue() == block

    array_buf = io.BytesIO()
    writer = CsvLogWriter(array_buf)
    writer.write_array(np.column_stack([cols[c] for c in writer.numeric_columns]), modes)
    assert array_buf.getvalue() == block

    tuples = [tuple(s.get(c) for c in COLUMNS) for s in samples]
    chunks = list(iter_csv_lines(iter(tuples), COLUMNS, chunk_rows=64))
    assert len(chunks) == 1 + math.ceil(n / 64)  # header, then one chunk per 64 rows
    assert "".join(chunks).encode() == block

    path = tmp_path / "log.csv"
    write_csv(path, cols, modes)
    assert path.read_bytes() == block


def test_more_rows_than_one_kernel_chunk():
    n = 10_000  # above CHUNK_ROWS
    cols = {"t_s": np.arange(n) * 0.02}
    lines = _block_bytes(cols, ["idle"] * n).decode().splitlines()
    assert len(lines) == n + 1 and lines[-1].startswith("199.98,idle,")


def test_read_csv_round_trips_to_ten_significant_digits(tmp_path):
    n = 500
    cols = _sample_columns(n, seed=5)
    modes = ["manual"] * n
    path = tmp_path / "log.csv"
    write_csv(path, cols, modes, extra_columns=("extra_x",))
    back = read_csv(path)
    assert list(back) == [*COLUMNS, "extra_x"]
    assert back["mode"] == modes
    assert np.isnan(back["extra_x"]).all()
    for c in NUMERIC:
        assert np.array_equal(np.isnan(back[c]), np.isnan(cols[c])), c
        np.testing.assert_allclose(back[c], cols[c], rtol=5e-10, equal_nan=True, err_msg=c)
    for c in INTEGER_COLUMNS:
        finite = ~np.isnan(back[c])
        assert np.array_equal(back[c][finite], np.round(back[c][finite]))


def test_stream_is_lazy_and_selects_columns():
    columns = ("t_s", "mode", "height_m", "wp_index")
    consumed = []

    def rows():
        for i in range(10_000):
            consumed.append(i)
            yield (i * 0.02, "waypoint", 5.0 + i * 1e-4, None if i < 5 else 2)

    stream = iter_csv_lines(rows(), columns, chunk_rows=100)
    assert next(stream) == "t_s,mode,height_m,wp_index\n"
    first = next(stream)
    assert len(consumed) == 100  # nothing beyond the first chunk was read
    assert first.splitlines()[:2] == ["0,waypoint,5,", "0.02,waypoint,5.0001,"]
    assert first.splitlines()[5] == "0.1,waypoint,5.0005,2"


@pytest.mark.parametrize("call, message", [
    (lambda w: w.write_row({"hieght_m": 1.0}), "not log columns: hieght_m"),
    (lambda w: w.write_row({"t_s": "1.0"}), "t_s: expected a number"),
    (lambda w: w.write_block({"t_s": np.zeros(3)}, ["idle"] * 2), r"t_s: expected shape \(2,\)"),
    (lambda w: w.write_block({"mode": np.zeros(1)}, ["idle"]), "mode: pass the modes"),
    (lambda w: w.write_array(np.zeros((2, 3)), ["idle"] * 2), r"expected shape \(2, 54\)"),
])
def test_bad_input_is_rejected_and_nothing_written(call, message):
    buf = io.BytesIO()
    writer = CsvLogWriter(buf)
    header = buf.getvalue()
    with pytest.raises(ValueError, match=message):
        call(writer)
    assert buf.getvalue() == header and writer.rows_written == 0


def test_stream_rejects_rows_of_the_wrong_width():
    with pytest.raises(ValueError, match="expected rows of 2 values"):
        list(iter_csv_lines([(1.0, 2.0, 3.0)], ("t_s", "height_m")))
