"""Decode speed: a recorded MAVLink capture -> flight-log samples, against a bare pymavlink parse.

Records a capture of the SITL telemetry streams (TelemetryStreamer at 50 Hz over a synthetic
flight) as raw MAVLink 2 bytes, then times, in the same run and on the same bytes, (a) a bare
pymavlink parse loop and (b) the same parse feeding SampleDecoder. Prints messages per second
for both and their ratio (targets: decoder >= 10,000 msg/s and >= 0.8 of the bare loop).

Usage: python bench/mavlink_decode.py [--seconds 120] [--repeats 5] [--chunk 1024]
"""

from __future__ import annotations

import argparse
import math
import time

from telemetry.columns import COLUMNS
from telemetry.mavlink.decoder import SampleDecoder
from telemetry.mavlink.dialect import mavlink
from telemetry.mavlink.encoder import TelemetryStreamer


class _Capture:
    """A write-only 'file' for pymavlink that keeps the bytes."""

    def __init__(self) -> None:
        self.data = bytearray()

    def write(self, buf: bytes) -> None:
        self.data += buf


def synthetic_sample(t: float) -> dict:
    """A flight-log row of a slow circle at 5 m height, every column filled."""
    sample = dict.fromkeys(COLUMNS, 0.0)
    yaw = (t * 6.0 + 180.0) % 360.0 - 180.0
    sample.update(t_s=t, mode="waypoint", north_m=20 * math.cos(t / 10), east_m=20 * math.sin(t / 10),
                  down_m=-5.0, height_m=5.0, vn_mps=-2 * math.sin(t / 10), ve_mps=2 * math.cos(t / 10),
                  yaw_deg=yaw, roll_deg=math.sin(t), pitch_deg=2.0, r_dps=6.0, wp_index=1, gps_sats=11,
                  battery_cpu_v=5.0, battery_motor_v=11.5)
    return sample


def record_capture(seconds: float) -> bytes:
    capture = _Capture()
    mav = mavlink.MAVLink(capture, srcSystem=1, srcComponent=1)
    streamer = TelemetryStreamer(origin=(45.5, -73.6, 30.0))
    for tick in range(int(seconds * 50)):
        for msg in streamer.messages(synthetic_sample(tick * 0.02), tick):
            mav.send(msg)
    return bytes(capture.data)


def bare_parse(data: bytes, chunk: int) -> int:
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    count = 0
    for start in range(0, len(data), chunk):
        messages = parser.parse_buffer(data[start:start + chunk])
        if messages:
            count += len(messages)
    return count


def decode(data: bytes, chunk: int) -> int:
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    decoder = SampleDecoder(vehicle_system=1)
    feed = decoder.feed
    samples = 0
    for start in range(0, len(data), chunk):
        for msg in parser.parse_buffer(data[start:start + chunk]) or ():
            if feed(msg) is not None:
                samples += 1
    assert decoder.counters.decoded == decoder.counters.messages
    return decoder.counters.messages


def best_rate(run, data: bytes, chunk: int, repeats: int) -> tuple[float, int]:
    best = 0.0
    count = 0
    for _ in range(repeats):
        start = time.perf_counter()
        count = run(data, chunk)
        best = max(best, count / (time.perf_counter() - start))
    return best, count


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=120.0, help="simulated seconds of capture")
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--chunk", type=int, default=1024, help="bytes per read, as from a socket")
    args = parser.parse_args()
    data = record_capture(args.seconds)
    bare_rates, decode_rates, ratios = [], [], []
    for _ in range(args.repeats):  # back to back, so each pair sees the same machine load
        bare, count = best_rate(bare_parse, data, args.chunk, 1)
        decoded, _ = best_rate(decode, data, args.chunk, 1)
        bare_rates.append(bare)
        decode_rates.append(decoded)
        ratios.append(decoded / bare)
    bare, decoded = max(bare_rates), max(decode_rates)
    ratio = sorted(ratios)[len(ratios) // 2]
    print(f"capture: {count} messages, {len(data)} bytes, {args.seconds:g} s of 50 Hz telemetry")
    print(f"bare pymavlink parse: {bare:,.0f} msg/s")
    print(f"decode into samples:  {decoded:,.0f} msg/s (target >= 10,000)")
    print(f"ratio decode/bare:    {ratio:.3f}, median of {args.repeats} back-to-back pairs "
          f"(range {min(ratios):.3f}-{max(ratios):.3f}; target >= 0.8)")


if __name__ == "__main__":
    main()
