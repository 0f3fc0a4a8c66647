"""50 WebSocket clients at 50 Hz on loopback: sample age at the clients, missed samples, tick jitter.

Starts a real server (`airship-gs serve`), flies the simulator in closed loop, connects N telemetry
clients that all keep up, and measures for D seconds:
  - the age of every sample at its client (receive time - the server's `t_wall` stamp), p50/p99/max;
  - missed samples per client (gaps in `seq`);
  - the 50 Hz loop's tick jitter (lateness against its absolute deadlines), from GET /api/session;
  - the database writer's CPU time per second of flight (the logging cost, in situ).
Targets (issue 4 sec 7): p99 age < 20 ms, no missed samples, jitter p99 < 5 ms.

Usage: .venv/bin/python bench/ws_fanout.py [--clients 50] [--seconds 30]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import multiprocessing
import sys
import time
from pathlib import Path

import websockets

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from bench._server import cpu_seconds, load_average, running_server  # noqa: E402

SAMPLE_PREFIX = '{"type": "sample"'


async def client(url: str, stop_at: float, ages: list[float], stats: dict) -> None:
    async with websockets.connect(url, max_size=None) as ws:
        last_seq = None
        while time.time() < stop_at:
            try:
                text = await asyncio.wait_for(ws.recv(), timeout=max(0.01, stop_at - time.time()))
            except asyncio.TimeoutError:
                break
            now = time.time()
            if not text.startswith(SAMPLE_PREFIX):
                continue
            msg = json.loads(text[:text.index(', "t_s"')] + "}")  # type, flight_id, seq, t_wall lead
            ages.append(now - msg["t_wall"])
            if last_seq is not None and msg["seq"] != last_seq + 1:
                stats["missed"] += msg["seq"] - last_seq - 1
            last_seq = msg["seq"]
            stats["received"] += 1


def pct(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


async def _clients(ws_url: str, n: int, stop_at: float) -> tuple[list[float], list[dict], float]:
    ages: list[float] = []
    stats = [{"missed": 0, "received": 0} for _ in range(n)]
    cpu0 = time.process_time()
    await asyncio.gather(*(client(ws_url, stop_at, ages, s) for s in stats))
    return ages, stats, time.process_time() - cpu0


def _worker(job: tuple[str, int, float]) -> tuple[list[float], list[dict], float]:
    return asyncio.run(_clients(*job))


def measure(ws_url: str, n: int, seconds: float, processes: int) -> tuple[list[float], list[dict], float]:
    """Ages, per-client stats and the clients' CPU seconds, with the clients spread over processes."""
    stop_at = time.time() + seconds
    shares = [n // processes + (i < n % processes) for i in range(processes)]
    with multiprocessing.Pool(processes) as pool:
        parts = pool.map(_worker, [(ws_url, k, stop_at) for k in shares if k])
    return [a for p in parts for a in p[0]], [s for p in parts for s in p[1]], sum(p[2] for p in parts)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clients", type=int, default=50)
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--processes", type=int, default=2, help="client processes sharing the clients")
    args = parser.parse_args()
    with running_server() as (url, api, pid):
        api.post("/api/session", json={"source": "sim"}).raise_for_status()
        api.put("/api/session/mode", json={"mode": "closed_loop", "setpoints": {"height_m": 3}}).raise_for_status()
        time.sleep(2.0)  # settle; then measure with everybody connected
        before = api.get("/api/session").json()
        server_cpu0, wall0 = cpu_seconds(pid), time.monotonic()
        ages, stats, client_cpu = measure(url.replace("http", "ws") + "/ws/telemetry", args.clients, args.seconds,
                                          args.processes)
        server_cpu = cpu_seconds(pid) - server_cpu0
        wall = time.monotonic() - wall0
        after = api.get("/api/session").json()
    ages_ms = [a * 1000 for a in ages]
    received = [s["received"] for s in stats]
    flight_s = after["t_s"] - before["t_s"]
    writer_cpu = after["db"]["writer_cpu_s"] - before["db"]["writer_cpu_s"]
    print(f"ws_fanout: {args.clients} clients in {args.processes} processes, {args.seconds:g} s, {load_average()}")
    print(f"  samples received per client: min {min(received)}, max {max(received)} "
          f"(expected about {int(args.seconds * 50)})")
    print(f"  missed samples (seq gaps), all clients: {sum(s['missed'] for s in stats)}")
    print(f"  sample age at the client: p50 {pct(ages_ms, 0.5):.2f} ms, p99 {pct(ages_ms, 0.99):.2f} ms, "
          f"max {max(ages_ms):.2f} ms   (target p99 < 20 ms)")
    loop = after["loop"]
    print(f"  tick jitter (last {min(loop['ticks'], 3000)} ticks): p50 {loop['jitter_p50_ms']:.3f} ms, "
          f"p99 {loop['jitter_p99_ms']:.3f} ms, max {loop['jitter_max_ms']:.3f} ms   (target p99 < 5 ms)")
    print(f"  late resets {loop['late_resets']}, skipped simulator steps {loop['skipped_steps']}, "
          f"clients kicked {after['ws']['kicked']}")
    print(f"  CPU: server {100 * server_cpu / wall:.0f} % of one core, the clients {100 * client_cpu / wall:.0f} %")
    print(f"  database writer: {100 * writer_cpu / flight_s:.2f} % of one core at 50 Hz "
          f"({writer_cpu:.3f} s CPU for {flight_s:.1f} s of flight)")


if __name__ == "__main__":
    main()
