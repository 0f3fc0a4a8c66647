"""Latency of the live path: a MAVLink frame leaving the vehicle -> its sample at a WebSocket client.

Starts `airship-gs serve --source mavlink:udpin:127.0.0.1:PORT` (a real server process with an
SQLite file in a temporary folder), plays a vehicle from this process (HEARTBEAT at 1 Hz, the
telemetry streams at 50 Hz with a sequence number in ATTITUDE.roll) and listens on /ws/telemetry.
The latency of each sample runs from the moment its ATTITUDE frame is sent (an upper bound of its
arrival at the server, 127.0.0.1) to the moment the WebSocket client has it. Prints p50, p99 and max
(target p99 < 20 ms).

Usage: python bench/mavlink_latency.py [--seconds 20]
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from websockets.sync.client import connect

from telemetry.columns import COLUMNS
from telemetry.mavlink.dialect import mavlink
from telemetry.mavlink.encoder import TelemetryStreamer

REPO = Path(__file__).resolve().parents[1]
SLOTS = 1000  # sequence numbers carried modulo this, as roll = slot / SLOTS rad


def free_port(kind: int) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Vehicle(threading.Thread):
    """Streams the SITL's telemetry set at 50 Hz from a UDP socket; records when each ATTITUDE left."""

    def __init__(self, port: int, seconds: float) -> None:
        super().__init__(daemon=True)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.addr = ("127.0.0.1", port)
        self.mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        self.streamer = TelemetryStreamer(origin=(45.5, -73.6, 30.0))
        self.seconds = seconds
        self.sent_at: dict[int, float] = {}

    def run(self) -> None:
        sample = dict.fromkeys(COLUMNS, 0.0)
        sample.update(mode="closed_loop", wp_index=None, gps_sats=10)
        start = time.perf_counter()
        tick = 0
        while time.perf_counter() - start < self.seconds:
            sample["t_s"] = tick * 0.02
            sample["roll_deg"] = (tick % SLOTS) / SLOTS * 57.29577951308232
            for msg in self.streamer.messages(sample, tick):
                frame = msg.pack(self.mav)
                self.mav.seq = (self.mav.seq + 1) % 256
                if msg.get_msgId() == mavlink.MAVLINK_MSG_ID_ATTITUDE:
                    self.sent_at[tick % SLOTS] = time.perf_counter()
                self.sock.sendto(frame, self.addr)
            tick += 1
            time.sleep(max(0.0, start + tick * 0.02 - time.perf_counter()))


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0)
    args = parser.parse_args()
    udp, http = free_port(socket.SOCK_DGRAM), free_port(socket.SOCK_STREAM)
    with tempfile.TemporaryDirectory() as data:
        env = {**os.environ, "AIRSHIP_GS_TOKEN": "bench-token"}
        server = subprocess.Popen([sys.executable, "-m", "cli.main", "serve", "--port", str(http),
                                   "--data-dir", data, "--source", f"mavlink:udpin:127.0.0.1:{udp}"],
                                  cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        try:
            deadline = time.monotonic() + 120
            while True:
                try:
                    ws = connect(f"ws://127.0.0.1:{http}/ws/telemetry")
                    break
                except OSError:
                    if time.monotonic() > deadline or server.poll() is not None:
                        raise SystemExit(f"server did not start: {server.stderr.read().decode()[-2000:]}")
                    time.sleep(0.2)
            vehicle = Vehicle(udp, args.seconds + 3.0)
            vehicle.start()
            latencies: list[float] = []
            warm_until = time.monotonic() + 3.0  # the session connects and the first samples settle
            with ws:
                while vehicle.is_alive():
                    try:
                        msg = json.loads(ws.recv(timeout=1.0))
                    except TimeoutError:
                        continue
                    got = time.perf_counter()
                    if msg.get("type") != "sample" or time.monotonic() < warm_until:
                        continue
                    slot = round(msg["roll_deg"] / 57.29577951308232 * SLOTS) % SLOTS
                    sent = vehicle.sent_at.get(slot)
                    if sent is not None and 0 <= got - sent < 1.0:
                        latencies.append(got - sent)
        finally:
            server.terminate()
            server.wait(30)
    if not latencies:
        raise SystemExit("no samples arrived")
    ms = [x * 1e3 for x in latencies]
    print(f"samples: {len(ms)} over {args.seconds:g} s (50 Hz MAVLink telemetry over UDP on 127.0.0.1)")
    print(f"frame sent -> WebSocket client: p50 {percentile(ms, 0.5):.2f} ms, p99 {percentile(ms, 0.99):.2f} ms, "
          f"max {max(ms):.2f} ms (target p99 < 20 ms)")


if __name__ == "__main__":
    main()
