"""CSV flight logs in the columns of shared/spec/flight-log-columns.md.

One header row (`COLUMNS`, then any extra columns), then one row per sample. Numbers are
written like C's ``%.10g`` (10 significant digits), an empty cell stands for None/NaN (not
known), `wp_index` and `gps_sats` are integers, `mode` is text.

Formatting is done by one numba kernel over a 2-D float block, so the simulator's per-column
numpy arrays are written at millions of cells per second (`bench/csv_speed.py`). The same
kernel serves `CsvLogWriter.write_row` (one sample dict), `CsvLogWriter.write_block` (numpy
columns), `iter_csv_lines` (database rows streamed in constant memory) and `iter_csv_blocks`
(blocks of rows as arrays).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from accel.jit import njit
from telemetry.columns import COLUMNS, INTEGER_COLUMNS, TEXT_COLUMNS

SIGNIFICANT_DIGITS = 10
CHUNK_ROWS = 4096
"""Rows formatted per kernel call (bounds the temporary buffer to a few MB)."""

_FLOAT, _INT = 0, 1  # column kinds; a text column's kind is 2 + its slot in the text codes
_CELL_BYTES = 24  # the longest cell '%.10g' can produce is 17 bytes ('-1.234567891e-308')
_POW10 = np.array([10.0 ** k for k in range(23)])  # exactly representable powers of ten
_IPOW10 = np.array([10 ** k for k in range(19)], dtype=np.int64)
_DIGIT_PAIRS = np.frombuffer(b"".join(b"%02d" % k for k in range(100)), dtype=np.uint8)


@njit(cache=True)
def _scaled_round(x: float, s: int) -> int:
    """round(x * 10**s) with one rounding for |s| <= 22 (exact powers of ten)."""
    while s > 22:
        x *= 1e22
        s -= 22
    while s < -22:
        x /= 1e22
        s += 22
    v = x * _POW10[s] if s >= 0 else x / _POW10[-s]
    return np.int64(math.floor(v + 0.5))


@njit(cache=True)
def _put_pairs(m: int, nd: int, out: np.ndarray, end: int) -> None:
    """Write the last `nd` digits of `m` so that they end before out[end], two at a time."""
    while nd >= 2:
        q = m // 100
        r = 2 * (m - 100 * q)
        out[end - 2] = _DIGIT_PAIRS[r]
        out[end - 1] = _DIGIT_PAIRS[r + 1]
        m = q
        end -= 2
        nd -= 2
    if nd:
        out[end - 1] = 48 + m % 10


@njit(cache=True)
def _put_digits(m: int, nd: int, out: np.ndarray, pos: int) -> int:
    """Write the last `nd` decimal digits of `m` (leading zeros included); return the new
    position. The two halves are independent, so the CPU overlaps them."""
    end = pos + nd
    if nd > 5:
        high = m // 100000
        _put_pairs(m - 100000 * high, 5, out, end)
        _put_pairs(high, nd - 5, out, end - 5)
    else:
        _put_pairs(m, nd, out, end)
    return end


@njit(cache=True)
def _put_int(v: int, out: np.ndarray, pos: int) -> int:
    if v < 0:
        out[pos] = 45
        pos += 1
        v = -v
    nd = 1
    while nd < 19 and v >= _IPOW10[nd]:
        nd += 1
    return _put_digits(v, nd, out, pos)


@njit(cache=True)
def _strip_zeros(m: int) -> tuple[int, int]:
    """A 10-digit mantissa without its trailing zeros, and how many digits remain."""
    nd = 10
    if m % 10:
        return m, nd
    if m % 100000000 == 0:
        m //= 100000000
        nd -= 8
    if m % 10000 == 0:
        m //= 10000
        nd -= 4
    if m % 100 == 0:
        m //= 100
        nd -= 2
    if m % 10 == 0:
        m //= 10
        nd -= 1
    return m, nd


@njit(cache=True)
def _insert_point(out: np.ndarray, start: int, nd: int, k: int) -> int:
    """Put a '.' after the first `k` of the `nd` digits at out[start:]; return the end."""
    for b in range(start + nd, start + k, -1):
        out[b] = out[b - 1]
    out[start + k] = 46
    return start + nd + 1


@njit(cache=True)
def _put_float(x: float, out: np.ndarray, pos: int) -> int:
    """Write `x` as '%.10g' does (NaN: nothing; +-0: '0'); return the new position."""
    if x != x:
        return pos
    if x == 0.0:
        out[pos] = 48
        return pos + 1
    if x < 0:
        out[pos] = 45
        pos += 1
        x = -x
    if x == np.inf:
        out[pos], out[pos + 1], out[pos + 2] = 105, 110, 102  # 'inf'
        return pos + 3
    p = 10  # SIGNIFICANT_DIGITS
    # decimal exponent e with 10**e <= x < 10**(e+1): estimated from the binary exponent
    # (2**(b-1) <= x < 2**b), then corrected by the rounded mantissa m (p digits)
    e = int(math.floor((math.frexp(x)[1] - 1) * 0.30102999566398120))
    m = _scaled_round(x, p - 1 - e)
    while m >= _IPOW10[p]:
        e += 1
        m = _scaled_round(x, p - 1 - e)
    m, nd = _strip_zeros(m)
    if -4 <= e < p:  # positional notation
        if e < 0:
            out[pos], out[pos + 1] = 48, 46  # '0.'
            pos += 2
            for _ in range(-e - 1):
                out[pos] = 48
                pos += 1
            return _put_digits(m, nd, out, pos)
        _put_digits(m, nd, out, pos)
        if nd > e + 1:
            return _insert_point(out, pos, nd, e + 1)
        for b in range(pos + nd, pos + e + 1):
            out[b] = 48
        return pos + e + 1
    # scientific notation: d[.ddd]e+XX
    _put_digits(m, nd, out, pos)
    pos = _insert_point(out, pos, nd, 1) if nd > 1 else pos + 1
    out[pos] = 101
    out[pos + 1] = 45 if e < 0 else 43
    e = -e if e < 0 else e
    return _put_digits(e, 3 if e >= 100 else 2, out, pos + 2)


@njit(cache=True)
def format_block(values: np.ndarray, kinds: np.ndarray, codes: np.ndarray,
                  text: np.ndarray, offsets: np.ndarray, out: np.ndarray) -> int:
    """CSV rows of `values` (n x k) into `out`; text cell (i, j) is entry codes[i, kinds[j]-2]
    of the table `text[offsets[c]:offsets[c+1]]`. Returns the number of bytes written."""
    n, k = values.shape
    pos = 0
    for i in range(n):
        for j in range(k):
            if j:
                out[pos] = 44
                pos += 1
            kind = kinds[j]
            if kind == 0:
                pos = _put_float(values[i, j], out, pos)
            elif kind == 1:
                x = values[i, j]
                if x == x:
                    pos = _put_int(np.int64(round(x)), out, pos)
            else:
                c = codes[i, kind - 2]
                for b in range(offsets[c], offsets[c + 1]):
                    out[pos] = text[b]
                    pos += 1
        out[pos] = 10
        pos += 1
    return pos


def _csv_cell(text: str) -> bytes:
    """A text cell, quoted as RFC 4180 requires when it holds a comma, quote or line break."""
    if any(ch in text for ch in ',"\r\n'):
        text = '"' + text.replace('"', '""') + '"'
    return text.encode()


class _RowFormatter:
    """Formats blocks of rows for a fixed column list (numbers as floats, text as strings)."""

    def __init__(self, columns: Sequence[str]):
        self.columns = tuple(columns)
        if len(set(self.columns)) != len(self.columns):
            raise ValueError("duplicate column names")
        self.text_columns = tuple(c for c in self.columns if c in TEXT_COLUMNS)
        slots = {c: 2 + i for i, c in enumerate(self.text_columns)}
        self._kinds = np.array([slots.get(c, _INT if c in INTEGER_COLUMNS else _FLOAT)
                                for c in self.columns], dtype=np.int64)
        self._table: dict[str, int] = {}
        self._cells: list[bytes] = []

    def header(self) -> bytes:
        return b",".join(_csv_cell(c) for c in self.columns) + b"\n"

    def _codes(self, texts: Sequence[Sequence[str | None]], n: int) -> np.ndarray:
        codes = np.zeros((n, max(len(texts), 1)), dtype=np.int64)
        for slot, column in enumerate(texts):
            if len(column) != n:
                raise ValueError(f"{self.text_columns[slot]}: {len(column)} values for {n} rows")
            table = self._table
            codes[:, slot] = [table[v] if v in table else self._add_text(v) for v in column]
        return codes

    def _add_text(self, value: str | None) -> int:
        self._table[value] = len(self._cells)
        self._cells.append(b"" if value is None else _csv_cell(str(value)))
        return self._table[value]

    def chunks(self, values: np.ndarray, texts: Sequence[Sequence[str | None]]
               ) -> Iterator[np.ndarray]:
        """CSV rows of `values` (n x len(columns), float; the text columns' entries ignored)
        with the text columns' strings in `texts` (one sequence per text column, in column
        order), as byte arrays of up to CHUNK_ROWS rows. Each array is only valid until the
        next one is requested (one buffer is reused); bad input raises before the first."""
        values = np.ascontiguousarray(values, dtype=np.float64)
        if values.ndim != 2 or values.shape[1] != len(self.columns):
            raise ValueError(f"expected an array of shape (n, {len(self.columns)}), "
                             f"got {values.shape}")
        n = values.shape[0]
        if len(texts) != len(self.text_columns):
            raise ValueError(f"expected text for {', '.join(self.text_columns) or 'no columns'}")
        codes = self._codes(texts, n)
        table = np.frombuffer(bytearray(b"".join(self._cells) or b"\0"), dtype=np.uint8)
        offsets = np.cumsum([0] + [len(c) for c in self._cells], dtype=np.int64)
        longest = max((len(c) for c in self._cells), default=0)
        rows = min(n, CHUNK_ROWS)
        out = np.empty(rows * (len(self.columns) * (_CELL_BYTES + longest) + 1), dtype=np.uint8)
        return self._fill(values, codes, table, offsets, out)

    def _fill(self, values: np.ndarray, codes: np.ndarray, table: np.ndarray,
              offsets: np.ndarray, out: np.ndarray) -> Iterator[np.ndarray]:
        for start in range(0, len(values), CHUNK_ROWS):
            stop = start + CHUNK_ROWS
            size = format_block(values[start:stop], self._kinds, codes[start:stop], table,
                                 offsets, out)
            yield out[:size]


def _number(column: str, value: Any) -> float:
    if value is None:
        return math.nan
    if isinstance(value, (bool, str)):
        raise ValueError(f"{column}: expected a number, got {value!r}")
    return float(value)


class CsvLogWriter:
    """Writes a flight log to a binary stream: the header now, then rows or blocks of rows.

    Every column of `COLUMNS` comes first, then `extra_columns` (numeric). A sample may leave
    a column out or give None/NaN: that cell is empty ("not known"). A key that is not a column
    is an error (it would be a misspelt field).
    """

    def __init__(self, stream: BinaryIO, extra_columns: Sequence[str] = ()):
        self.columns = (*COLUMNS, *extra_columns)
        self._formatter = _RowFormatter(self.columns)
        self._numeric = [c for c in self.columns if c not in TEXT_COLUMNS]
        self._stream = stream
        self.rows_written = 0
        stream.write(self._formatter.header())

    def _check_keys(self, keys: Iterable[str]) -> None:
        unknown = sorted(set(keys) - set(self.columns))
        if unknown:
            raise ValueError(f"not log columns: {', '.join(unknown)}")

    def write_row(self, sample: Mapping[str, Any]) -> None:
        """One sample, a dict keyed by column name."""
        self._check_keys(sample)
        values = np.array([[math.nan if c in TEXT_COLUMNS else _number(c, sample.get(c))
                            for c in self.columns]])
        texts = [[sample.get(c)] for c in self._formatter.text_columns]
        self._write(values, texts)

    def write_block(self, columns: Mapping[str, np.ndarray], modes: Sequence[str]) -> None:
        """Many samples: one 1-D array per numeric column (all of length n) and n modes."""
        self._check_keys(columns)
        if "mode" in columns:
            raise ValueError("mode: pass the modes as the `modes` argument")
        n = len(modes)
        values = np.full((n, len(self.columns)), math.nan)
        for j, column in enumerate(self.columns):
            if column in columns:
                data = np.asarray(columns[column], dtype=np.float64)
                if data.shape != (n,):
                    raise ValueError(f"{column}: expected shape ({n},), got {data.shape}")
                values[:, j] = data
        self._write(values, [modes])

    def write_array(self, values: np.ndarray, modes: Sequence[str]) -> None:
        """Many samples as one (n x len(numeric_columns)) array, columns in `numeric_columns`
        order (every column but `mode`), plus n modes."""
        values = np.asarray(values, dtype=np.float64)
        if values.ndim != 2 or values.shape != (len(modes), len(self._numeric)):
            raise ValueError(f"expected shape ({len(modes)}, {len(self._numeric)}), "
                             f"got {values.shape}")
        full = np.empty((len(modes), len(self.columns)))
        full[:, [self.columns.index(c) for c in self._numeric]] = values
        self._write(full, [modes])

    @property
    def numeric_columns(self) -> list[str]:
        """The column order `write_array` expects."""
        return list(self._numeric)

    def _write(self, values: np.ndarray, texts: list[Sequence[str | None]]) -> None:
        for chunk in self._formatter.chunks(values, texts):
            self._stream.write(chunk)
        self.rows_written += len(values)


def write_csv(path: str | Path, columns: Mapping[str, np.ndarray], modes: Sequence[str],
              extra_columns: Sequence[str] = ()) -> None:
    """Write a whole log (numpy columns and modes) to `path`."""
    with open(path, "wb") as stream:
        CsvLogWriter(stream, extra_columns).write_block(columns, modes)


def iter_csv_lines(rows: Iterable[Sequence[Any]], columns: Sequence[str] = COLUMNS,
                   chunk_rows: int = CHUNK_ROWS) -> Iterator[str]:
    """CSV text in chunks: the header, then `rows` (tuples in `columns` order, None for not
    known), `chunk_rows` at a time, so a long flight streams in constant memory."""
    formatter = _RowFormatter(columns)
    text_index = [columns.index(c) for c in formatter.text_columns]
    yield formatter.header().decode()
    chunk: list[Sequence[Any]] = []
    for row in rows:
        chunk.append(row)
        if len(chunk) == chunk_rows:
            yield _format_rows(formatter, chunk, text_index)
            chunk = []
    if chunk:
        yield _format_rows(formatter, chunk, text_index)


def iter_csv_blocks(blocks: Iterable[tuple[np.ndarray, Sequence[Sequence[str | None]]]],
                    columns: Sequence[str] = COLUMNS) -> Iterator[str]:
    """CSV text: the header, then one text chunk per block: `values` (n x len(columns), float,
    NaN for not known; the text columns' entries ignored) and the text columns' values (one
    sequence of n per text column, in column order), e.g. decoded from a database's binary copy."""
    formatter = _RowFormatter(columns)
    yield formatter.header().decode()
    for values, texts in blocks:
        yield "".join(str(chunk, "utf-8") for chunk in formatter.chunks(values, texts))


def _format_rows(formatter: _RowFormatter, rows: list[Sequence[Any]],
                 text_index: list[int]) -> str:
    cells = np.array([tuple(r) for r in rows], dtype=object)
    if cells.ndim != 2 or cells.shape[1] != len(formatter.columns):
        raise ValueError(f"expected rows of {len(formatter.columns)} values")
    texts = [cells[:, j].tolist() for j in text_index]
    cells[:, text_index] = None
    return "".join(str(chunk, "utf-8") for chunk in formatter.chunks(cells.astype(np.float64),
                                                                       texts))


def read_csv(path: str | Path) -> dict[str, Any]:
    """A log written by this module: column -> float array (NaN for empty cells), except
    text columns (`mode`), which are lists of strings."""
    with open(path, newline="") as stream:
        reader = csv.reader(stream)
        header = next(reader)
        cells = list(reader)
    data: dict[str, Any] = {}
    for j, column in enumerate(header):
        values = [row[j] for row in cells]
        if column in TEXT_COLUMNS:
            data[column] = values
        else:
            data[column] = np.array([float(v) if v else math.nan for v in values])
    return data
