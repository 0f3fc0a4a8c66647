"""CSV flight-log write speed: a 600 s flight at 50 Hz (30,000 rows x every log column).

Prints rows/s and seconds for `CsvLogWriter.write_block` (numpy columns, what the simulator
produces), for `iter_csv_lines` (database rows as tuples, what the server streams) and for
`write_row` (one dict per sample), each with random full-precision values in every numeric
column (the worst case) and with a simulator-like log (smooth signals, constant setpoints,
blank battery/GPS columns). Best of 3 runs, wall-clock and CPU time; the first call's numba
compile/cache-load time is printed apart.
Run: .venv/bin/python bench/csv_speed.py
"""

from __future__ import annotations

import io
import math
import time

import numpy as np

from telemetry.columns import COLUMNS, INTEGER_COLUMNS
from telemetry.csvlog import CsvLogWriter, iter_csv_lines

ROWS = 30_000  # 600 s at 50 Hz
NUMERIC = [c for c in COLUMNS if c != "mode"]


def random_log(rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Every numeric column full of random values (17 significant digits each)."""
    cols = {c: rng.standard_normal(ROWS) * 10.0 ** rng.integers(-3, 4) for c in NUMERIC}
    for c in INTEGER_COLUMNS:
        cols[c] = rng.integers(0, 12, ROWS).astype(float)
    return cols


def sim_like_log(rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Smooth signals, constant setpoints, blank columns, as a simulated flight looks."""
    t = np.arange(ROWS) * 0.02
    cols = {c: np.sin(0.05 * t * (1 + i % 7)) * (1 + i) + rng.normal(0, 1e-3, ROWS)
            for i, c in enumerate(NUMERIC)}
    cols["t_s"] = t
    for c in ("roll_d_deg", "pitch_d_deg", "yaw_d_deg", "u_d_mps", "height_d_m"):
        cols[c] = np.full(ROWS, 5.0)
    for c in ("yaw_rate_d_dps", "xtrack_m", "vtrack_m", "battery_cpu_v", "battery_motor_v",
              "gps_sats"):
        cols[c] = np.full(ROWS, math.nan)
    cols["wp_index"] = (t // 60).astype(float)
    return cols


def timed(label: str, run) -> None:
    """Wall-clock and this process's CPU time (the machine may be shared), best of 3."""
    best_wall = best_cpu = math.inf
    for _ in range(3):
        wall, cpu = time.perf_counter(), time.process_time()
        size = run()
        best_wall = min(best_wall, time.perf_counter() - wall)
        best_cpu = min(best_cpu, time.process_time() - cpu)
    print(f"{label:52s} {best_wall:6.3f} s wall {ROWS / best_wall:9,.0f} rows/s | "
          f"{best_cpu:6.3f} s CPU {ROWS / best_cpu:9,.0f} rows/s | {size / 1e6:4.1f} MB")


def block(cols: dict[str, np.ndarray], modes: list[str]) -> int:
    buf = io.BytesIO()
    CsvLogWriter(buf).write_block(cols, modes)
    return buf.tell()


def streamed(rows: list[tuple]) -> int:
    return sum(len(chunk) for chunk in iter_csv_lines(rows, COLUMNS))


def row_by_row(samples: list[dict]) -> int:
    buf = io.BytesIO()
    writer = CsvLogWriter(buf)
    for sample in samples:
        writer.write_row(sample)
    return buf.tell()


def main() -> None:
    rng = np.random.default_rng(0)
    modes = ["closed_loop"] * (ROWS // 2) + ["waypoint"] * (ROWS - ROWS // 2)
    start = time.perf_counter()
    block({c: np.zeros(1) for c in NUMERIC}, ["idle"])
    print(f"first call (numba compile or cache load): {time.perf_counter() - start:.2f} s")
    print(f"{ROWS} rows x {len(COLUMNS)} columns")
    for name, cols in (("random values", random_log(rng)), ("simulator-like", sim_like_log(rng))):
        timed(f"write_block, {name}", lambda: block(cols, modes))
        rows = [tuple(m if c == "mode" else (None if math.isnan(v) else v)
                      for c, v in zip(COLUMNS, values))
                for m, values in zip(modes, zip(*[cols.get(c, np.zeros(ROWS)) for c in COLUMNS]))]
        timed(f"iter_csv_lines (tuples), {name}", lambda: streamed(rows))
    samples = [dict(zip(COLUMNS, row)) for row in rows]
    timed("write_row (one dict per sample), simulator-like", lambda: row_by_row(samples))


if __name__ == "__main__":
    main()
