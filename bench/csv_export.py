"""CSV export of a one-hour 50 Hz flight (180,000 rows): rows per second and memory, against the
sqlite3 shell's own `.mode csv` export of the same rows, in the same run.

Builds an SQLite file with one flight: 10 simulated minutes (closed loop, a climb and turns) repeated
six times with the time shifted, so the numbers have real flight-log digits. Then, alternating, best
of three each:
  - sqlite3 shell: `sqlite3 -csv DB "SELECT <columns> ... ORDER BY seq" > /dev/null`;
  - the server's generator (`server.csv_export.iter_flight_csv`), consumed in-process, with the
    peak of Python allocations while it runs (tracemalloc: constant memory means it does not grow
    with the flight);
  - GET /api/flights/{id}/log.csv from a real server over loopback, streamed to nowhere.
Target (issue 4 sec 7): the export at least half the shell's speed.

Usage: .venv/bin/python bench/csv_export.py [--minutes 60]
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path
from typing import Callable

import httpx

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from bench._server import load_average, running_server  # noqa: E402
from server.csv_export import iter_flight_csv  # noqa: E402
from server.db.engine import make_engine  # noqa: E402
from server.db.migrate import upgrade  # noqa: E402
from server.db.models import Flight, samples  # noqa: E402
from server.runtime.session import clean_row  # noqa: E402
from server.sources.sim import SimSessionRequest, SimSource  # noqa: E402
from telemetry.columns import COLUMNS  # noqa: E402

BLOCK_MIN = 10


def build(db_path: Path, minutes: int) -> int:
    """The database with one flight of `minutes` at 50 Hz; returns the row count."""
    source = SimSource(SimSessionRequest())
    source.set_mode("closed_loop", {"setpoints": {"height_m": 5.0}})
    block = []
    for i in range(BLOCK_MIN * 60 * 50):
        if i % 3000 == 1500:
            source.set_setpoints({"yaw_deg": (i // 3000) * 37.0 % 360 - 180, "u_mps": 0.8}, streamed=False)
        block.append(clean_row(source.produce(1)[0]))
    engine = make_engine(f"sqlite:///{db_path}")
    upgrade(engine)
    with engine.begin() as conn:
        conn.execute(Flight.__table__.insert().values(id=1, status="completed", source="sim", config={},
                                                       gains={}, sample_count=0, duration_s=0.0))
        seq = 0
        for rep in range(minutes // BLOCK_MIN):
            rows = []
            for row in block:
                seq += 1
                rows.append({**row, "seq": seq, "t_s": row["t_s"] + rep * BLOCK_MIN * 60})
            conn.execute(samples.insert().values(flight_id=1), rows)
    engine.dispose()
    return seq


def time_shell(db_path: Path) -> float:
    select = f"SELECT {', '.join(COLUMNS)} FROM samples WHERE flight_id = 1 ORDER BY seq"
    started = time.perf_counter()
    subprocess.run(["sqlite3", "-csv", str(db_path), select], stdout=subprocess.DEVNULL, check=True)
    return time.perf_counter() - started


def time_generator(db_url: str) -> tuple[float, int]:
    engine = make_engine(db_url)
    started = time.perf_counter()
    size = sum(len(chunk) for chunk in iter_flight_csv(engine, 1))
    elapsed = time.perf_counter() - started
    engine.dispose()
    return elapsed, size


def peak_memory(db_url: str, t_to: float | None) -> float:
    """Peak Python allocations (MB) while exporting the flight up to `t_to` (None: all of it)."""
    engine = make_engine(db_url)
    tracemalloc.start()
    for _ in iter_flight_csv(engine, 1, t_to=t_to):
        pass
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    engine.dispose()
    return peak / 1e6


def time_http(url: str) -> float:
    started = time.perf_counter()
    with httpx.stream("GET", f"{url}/api/flights/1/log.csv", timeout=300) as r:
        r.raise_for_status()
        for _ in r.iter_raw(1 << 20):
            pass
    return time.perf_counter() - started


def compare(reference: tuple[str, str], time_reference: Callable[[], float], db_url: str, server_url: str,
            rows: int, minutes: int) -> None:
    """Best of three, alternating: the database's own CSV tool (`reference`: its name and short name),
    the server's generator and GET .../log.csv over HTTP; then the generator's peak memory for the
    whole flight and for its first tenth. Prints rows per second and the ratios."""
    times: tuple[list[float], list[float], list[float]] = ([], [], [])
    for _ in range(3):
        times[0].append(time_reference())
        elapsed, size = time_generator(db_url)
        times[1].append(elapsed)
        times[2].append(time_http(server_url))
    best_ref, best_gen, best_http = (min(t) for t in times)
    peak_all, peak_tenth = peak_memory(db_url, None), peak_memory(db_url, minutes * 6.0)
    name, short = reference
    print(f"  {name + ':':26s} {rows / best_ref:10.0f} rows/s")
    print(f"  server generator:          {rows / best_gen:10.0f} rows/s  ({best_ref / best_gen:.2f} x {short}; "
          f"{size / 1e6:.0f} MB of CSV)")
    print(f"  peak Python memory while exporting: {peak_all:.1f} MB for all of it, "
          f"{peak_tenth:.1f} MB for its first tenth (constant memory)")
    print(f"  GET .../log.csv over HTTP: {rows / best_http:10.0f} rows/s  ({best_ref / best_http:.2f} x {short})"
          "   (target >= 0.5)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=int, default=60)
    args = parser.parse_args()
    if shutil.which("sqlite3") is None:
        sys.exit("csv_export: the sqlite3 command-line shell is needed (apt-get install sqlite3)")
    with tempfile.TemporaryDirectory() as scratch:
        data = Path(scratch)
        db_path = data / "airship-gs.sqlite3"
        t0 = time.perf_counter()
        n = build(db_path, args.minutes)
        print(f"csv_export: {n} rows x {len(COLUMNS)} columns built in {time.perf_counter() - t0:.1f} s; {load_average()}")
        with running_server(data) as (url, _api, _pid):
            compare(("sqlite3 shell .mode csv", "the shell"), lambda: time_shell(db_path), f"sqlite:///{db_path}",
                    url, n, args.minutes)


if __name__ == "__main__":
    main()
