"""The cost of logging a 50 Hz flight to the database, as a fraction of one core.

The runtime's own code path: rows the simulator produced, made SQL-safe (`clean_row`), buffered,
and written by `SampleWriter` in one transaction per commit interval (0.5 s: 25 rows), against a
real SQLite file (WAL). The writer counts its thread's CPU time; the loop's part (clean_row and the
buffer append) is timed too. Reported per second of flight.
Target (issue 4 sec 7): under 5 % of one core.

Usage: .venv/bin/python bench/logging_cost.py [--seconds 120]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from bench._server import load_average  # noqa: E402
from server.db.engine import make_engine  # noqa: E402
from server.db.migrate import upgrade  # noqa: E402
from server.db.models import Flight  # noqa: E402
from server.db.writer import SampleWriter, WriteBatch  # noqa: E402
from server.runtime.session import clean_row  # noqa: E402
from server.sources.sim import SimSessionRequest, SimSource  # noqa: E402

RATE_HZ = 50
COMMIT_S = 0.5


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=120.0, help="flight time to log")
    args = parser.parse_args()
    source = SimSource(SimSessionRequest())
    source.set_mode("closed_loop", {"setpoints": {"height_m": 4.0}})
    rows = [source.produce(1)[0] for _ in range(int(args.seconds * RATE_HZ))]
    with tempfile.TemporaryDirectory() as scratch:
        engine = make_engine(f"sqlite:///{scratch}/gs.sqlite3")
        upgrade(engine)
        with engine.begin() as conn:
            conn.execute(Flight.__table__.insert().values(id=1, status="active", source="sim", config={},
                                                           gains={}, sample_count=0, duration_s=0.0))
        writer = SampleWriter(engine)
        per_batch = int(RATE_HZ * COMMIT_S)
        loop_cpu = 0.0
        for start in range(0, len(rows), per_batch):
            t0 = time.thread_time()
            batch = []
            for seq, row in enumerate(rows[start:start + per_batch], start + 1):
                clean = clean_row(row)
                clean["seq"] = seq
                batch.append(clean)
            loop_cpu += time.thread_time() - t0
            writer.submit(WriteBatch(1, batch, [], {"sample_count": start + len(batch)})).result()
        writer.close()
        engine.dispose()
    flight_s = len(rows) / RATE_HZ
    print(f"logging_cost: {len(rows)} samples ({flight_s:g} s at {RATE_HZ} Hz) in batches of {per_batch}; "
          f"{load_average()}")
    print(f"  writer thread: {100 * writer.cpu_s / flight_s:.2f} % of one core "
          f"({1e6 * writer.cpu_s / len(rows):.0f} us CPU per sample)")
    print(f"  loop side (clean_row + buffer): {100 * loop_cpu / flight_s:.2f} % of one core")
    print(f"  total: {100 * (writer.cpu_s + loop_cpu) / flight_s:.2f} % of one core   (target < 5 %)")


if __name__ == "__main__":
    main()
