"""Import speed: a 23-minute quadcopter .tlog (about 2.7 MB, written with pymavlink's packing by
tests/mavlink/tlogs.py: ArduPilot-like streams, ids outside the common dialect, drops, bad CRCs)
stored as a flight by server.imports.import_log into a fresh SQLite file, as `airship-gs import`
and POST /api/flights/import do. Prints the file's size, messages, samples, events and seconds
(target: under 10 s), and the decode alone (telemetry.mavlink.tlogread) for comparison.

Usage: python bench/import_speed.py [--minutes 23] [--repeats 3] [--tlog PATH (import this one instead)]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from server.db.engine import make_engine
from server.db.migrate import upgrade
from server.imports import import_log
from telemetry.mavlink.tlogread import read_tlog
from tests.mavlink.tlogs import write_quad_tlog


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=23.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--tlog", type=Path, help="a .tlog to import instead of the generated one")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        path = args.tlog
        if path is None:
            path = folder / "quad-23min.tlog"
            write_quad_tlog(path, seconds=args.minutes * 60.0, unknown_period=4)
        print(f"{path.name}: {path.stat().st_size / 1e6:.2f} MB")
        started = time.perf_counter()
        log = read_tlog(path)
        decode_s = time.perf_counter() - started
        print(f"decode only: {log.frames} messages, {len(log.samples)} samples, {log.duration_s / 60:.1f} min "
              f"of log in {decode_s:.2f} s")
        best = None
        for repeat in range(args.repeats):
            engine = make_engine(f"sqlite:///{(folder / f'gs-{repeat}.sqlite3').as_posix()}")
            upgrade(engine)
            result = import_log(engine, folder / f"tlogs-{repeat}", path)
            engine.dispose()
            print(f"import {repeat + 1}: {result.messages} messages, {result.samples} samples, "
                  f"{result.events} events in {result.seconds:.2f} s")
            best = result.seconds if best is None else min(best, result.seconds)
        print(f"best import: {best:.2f} s (target < 10 s)")


if __name__ == "__main__":
    main()
