"""CSV export of a one-hour 50 Hz flight (180,000 rows) on PostgreSQL: rows per second and memory,
against `psql \\copy (SELECT ...) TO STDOUT CSV` of the same rows, in the same run.

The flight is bench/csv_export.py's (10 simulated minutes repeated six times), built in SQLite
there and copied into a database of a throwaway PostgreSQL cluster (tests/postgres.py: Debian's
server binaries, a Unix socket in a temporary folder). Then, alternating, best of three each:
  - psql: `\\copy (SELECT <columns> ... ORDER BY seq) TO STDOUT WITH (FORMAT csv)` > /dev/null;
  - the server's generator (`server.csv_export.iter_flight_csv`), consumed in-process, with the
    peak of Python allocations while it runs (tracemalloc: constant memory means it does not grow
    with the flight);
  - GET /api/flights/{id}/log.csv from a real `airship-gs serve --db postgresql+psycopg://...`
    over loopback, streamed to nowhere.
Target (issue 21 sec 2): the HTTP export at least half psql's speed, in constant memory.

Usage: .venv/bin/python -m bench.csv_export_pg [--minutes 60]
"""

from __future__ import annotations

import argparse
import os
import sqlite3
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from sqlalchemy.engine import make_url

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from bench._server import load_average, running_server  # noqa: E402
from bench.csv_export import build, compare  # noqa: E402
from server.db.engine import make_engine  # noqa: E402
from server.db.migrate import upgrade  # noqa: E402
from telemetry.columns import COLUMNS  # noqa: E402
from tests.postgres import SUPERUSER, Cluster, running_cluster, server_bin  # noqa: E402

SELECT = f"SELECT {', '.join(COLUMNS)} FROM samples WHERE flight_id = 1 ORDER BY seq"


def load(cluster: Cluster, sqlite_path: Path) -> str:
    """A new database on the cluster holding the SQLite file's flight (COPY FROM); returns its URL."""
    url = cluster.new_database("bench")
    engine = make_engine(url)
    upgrade(engine)
    engine.dispose()
    names = ["flight_id", "seq", *COLUMNS]
    source = sqlite3.connect(sqlite_path)
    flight = source.execute("SELECT id, status, source, config, gains, sample_count, duration_s, started_at "
                            "FROM flights").fetchall()
    with cluster.connect(make_url(url).database) as conn, conn.cursor() as cur:
        cur.executemany("INSERT INTO flights (id, status, source, config, gains, sample_count, duration_s, "
                        "started_at) VALUES (%s, %s, %s, %s, %s, %s, %s, %s)", flight)
        with cur.copy(f"COPY samples ({', '.join(names)}) FROM STDIN") as copy:
            for row in source.execute(f"SELECT {', '.join(names)} FROM samples ORDER BY flight_id, seq"):
                copy.write_row(row)
        cur.execute("ANALYZE samples")
    source.close()
    return url


def time_psql(cluster: Cluster, database: str) -> float:
    command = [str(server_bin() / "psql"), "-X", "-q", "-h", str(cluster.folder), "-U", SUPERUSER, "-d", database,
               "-c", f"\\copy ({SELECT}) TO STDOUT WITH (FORMAT csv)"]
    started = time.perf_counter()
    subprocess.run(command, stdout=subprocess.DEVNULL, check=True)
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=int, default=60)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch, running_cluster() as cluster:
        data = Path(scratch)
        t0 = time.perf_counter()
        n = build(data / "flight.sqlite3", args.minutes)
        url = load(cluster, data / "flight.sqlite3")
        database = make_url(url).database
        print(f"csv_export_pg: {n} rows x {len(COLUMNS)} columns built in {time.perf_counter() - t0:.1f} s; "
              f"{load_average()}")
        os.environ["AIRSHIP_GS_DB"] = url  # the served process's database
        with running_server(data) as (server_url, _api, _pid):
            compare(("psql \\copy ... csv", "psql"), lambda: time_psql(cluster, database), url, server_url, n,
                    args.minutes)


if __name__ == "__main__":
    main()
