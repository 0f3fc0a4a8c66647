"""kill -9 during a flight: after a restart the flight is `interrupted` and its log holds every sample
up to at most one second before the kill (a real uvicorn process, a real SQLite file or PostgreSQL
database)."""

from __future__ import annotations

import csv
import io
import json
import os
import signal
import subprocess
import sys
import time
from contextlib import contextmanager
from datetime import datetime, timedelta, timezone

import httpx
import pytest
from websockets.sync.client import connect

from tests.waiting import wait_until

from .conftest import AUTH, TOKEN, WARM_UP_S


@contextmanager
def serve(data_dir, db: str | None = None):
    """`airship-gs serve --port 0` (on `db`, default the data folder's SQLite file) as a child
    process; yields (process, base URL)."""
    env = {**os.environ, "AIRSHIP_GS_TOKEN": TOKEN}
    proc = subprocess.Popen([sys.executable, "-m", "cli.main", "serve", "--port", "0", "--data-dir", str(data_dir),
                             *(["--db", db] if db else [])],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    try:
        line = proc.stdout.readline()
        assert "ground station at http://127.0.0.1:" in line, line
        url = line.split(" at ")[1].split("/ ")[0].rstrip("/")
        def warmed_up() -> bool:
            assert proc.poll() is None, f"the server exited with {proc.returncode}"
            try:
                return httpx.get(f"{url}/api/health", timeout=2).json()["warmed_up"]
            except httpx.TransportError:
                return False
        wait_until(warmed_up, WARM_UP_S, "the server to come up and warm up", interval_s=0.1)
        yield proc, url
    finally:
        if proc.poll() is None:
            proc.terminate()
            proc.wait(30)


WARP = 4.0
pytestmark = pytest.mark.backends("sqlite", "postgresql")


@pytest.mark.slow
def test_kill_9_mid_flight_loses_at_most_the_last_second(tmp_path, database_url):
    with serve(tmp_path, database_url) as (proc, url):
        api = httpx.Client(base_url=url, headers=AUTH, timeout=30)
        flight_id = api.post("/api/session", json={"source": "sim"}).json()["flight_id"]
        api.put("/api/session/mode", json={"mode": "closed_loop", "setpoints": {"height_m": 2.0}})
        api.put("/api/session/sim", json={"time_warp": WARP})  # flight time runs ahead of the clock
        with connect(url.replace("http", "ws") + "/ws/telemetry") as ws:
            last_seen, deadline = None, time.monotonic() + 60
            while last_seen is None or last_seen < 3.0 * WARP:  # flown for about 3 s of the clock
                assert time.monotonic() < deadline, f"the flight did not reach {3.0 * WARP} s in 60 s: {last_seen}"
                msg = json.loads(ws.recv(timeout=5))
                if msg["type"] == "sample":
                    last_seen = msg["t_s"]
            os.kill(proc.pid, signal.SIGKILL)  # right after a sample: nothing gets to shut down
            killed_at = datetime.now(timezone.utc)
        proc.wait(10)
    assert last_seen is not None and last_seen > 2.0

    with serve(tmp_path, database_url) as (_, url):
        api = httpx.Client(base_url=url, headers=AUTH, timeout=30)
        flight = api.get(f"/api/flights/{flight_id}").json()
        assert flight["status"] == "interrupted" and flight["ended_at"] is not None
        assert api.get("/api/flights", params={"status": "interrupted"}).json()[0]["id"] == flight_id
        rows = list(csv.DictReader(io.StringIO(api.get(f"/api/flights/{flight_id}/log.csv").text)))
    times = [float(r["t_s"]) for r in rows]
    assert times[0] == 0.0 and all(abs(b - a - 0.02) < 1e-9 for a, b in zip(times, times[1:]))  # no gaps
    assert times[-1] >= last_seen - WARP * 1.0, (times[-1], last_seen)  # 1 s of the clock
    assert flight["sample_count"] == len(rows) and rows[-1]["mode"] == "closed_loop"
    # it ended when its log was last written, not at its start plus 4x its wall-clock time
    ended = datetime.fromisoformat(flight["ended_at"])
    assert timedelta(0) <= killed_at - ended < timedelta(seconds=1.5), (killed_at, ended)
    assert flight["duration_s"] > 2 * (ended - datetime.fromisoformat(flight["started_at"])).total_seconds()
