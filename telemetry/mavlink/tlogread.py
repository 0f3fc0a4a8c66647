""".tlog -> flight-log samples and events, through the live link's decoder (telemetry.mavlink.decoder).

One clock: the tlog's own timestamps (the 8-byte arrival time before each frame). A sample's `t_s`
is its frame's arrival time after the log's first frame; events are stamped the same way. Link
gaps are found as the live link finds them (telemetry.mavlink.link): no HEARTBEAT of the vehicle
for `link_timeout_s` is `link_lost` (stamped when the timeout ran out), the next one
`link_restored`; the first one is `link_up`.

pymavlink reads the log (`mavutil.mavlink_connection(path)`, robust parsing): MAVLink 1 and 2,
truncated at the end or not; frames with a bad CRC and runs of other bytes are counted by the
decoder (`LinkCounters.bad_crc`, `bad_data`) and otherwise skipped.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from telemetry.mavlink.decoder import NO_ORIGIN, LinkCounters, SampleDecoder
from telemetry.mavlink.dialect import DIALECT, mavlink, mavutil

LINK_TIMEOUT_S = 3.0  # as telemetry.mavlink.link.LINK_TIMEOUT_S
MAX_FAILURES = 100  # pymavlink errors in a row: the reader stops there


class TlogError(ValueError):
    """The file is not a MAVLink log (or holds no frame at all)."""


@dataclass
class TlogSamples:
    """What a .tlog holds, decoded."""

    samples: list[dict[str, Any]] = field(default_factory=list)  # sample fields + t_s (tlog clock), NO_ORIGIN
    boot_s: list[float] = field(default_factory=list)  # per sample: the vehicle's boot clock (ATTITUDE)
    events: list[dict[str, Any]] = field(default_factory=list)  # decoder and link events + t_s
    counters: LinkCounters = field(default_factory=LinkCounters)
    frames: int = 0  # well-formed frames (messages), every system's, unknown ids included
    vehicle_type: int | None = None  # MAV_TYPE of the vehicle's first HEARTBEAT
    vehicle_autopilot: int | None = None
    start_unix_s: float | None = None  # the first frame's timestamp
    end_unix_s: float | None = None
    origin: tuple[float, float, float] | None = None
    origin_source: str | None = None

    @property
    def duration_s(self) -> float:
        if self.start_unix_s is None or self.end_unix_s is None:
            return 0.0
        return self.end_unix_s - self.start_unix_s


def read_tlog(path: str | Path, *, origin: tuple[float, float, float] | None = None,
              vehicle_system: int | None = None, link_timeout_s: float = LINK_TIMEOUT_S) -> TlogSamples:
    """Decode a .tlog (see the module docstring). OSError when it cannot be read; TlogError when
    it holds no MAVLink frame."""
    path = Path(path)
    if path.stat().st_size == 0:
        raise TlogError("empty file")
    try:
        log = mavutil.mavlink_connection(str(path), dialect=DIALECT, robust_parsing=True)
    except OSError:
        raise
    except Exception as exc:  # pymavlink's index of the file fails on some garbage
        raise TlogError(f"not a MAVLink log (pymavlink: {type(exc).__name__})") from None
    log.mav.robust_parsing = True
    decoder = SampleDecoder(vehicle_system=vehicle_system, origin=origin)
    out = TlogSamples(counters=decoder.counters)
    samples, boot_s, events = out.samples, out.boot_s, out.events
    feed = decoder.feed
    counters = decoder.counters
    start = None
    last_heartbeat: float | None = None
    link_ok = False
    losses = 0
    stamp = 0.0
    failures = 0
    try:
        while True:
            try:
                msg = log.recv_msg()
            except Exception:  # pymavlink raises on a few malformed inputs even when robust
                counters.bad_data += 1
                failures += 1
                if failures > MAX_FAILURES:  # it does not get past them: the rest is unreadable
                    break
                continue
            failures = 0
            if msg is None:
                break
            stamp = getattr(msg, "_timestamp", stamp) or stamp
            msg_id = msg.get_msgId()
            if msg_id != mavlink.MAVLINK_MSG_ID_BAD_DATA:
                out.frames += 1
                if start is None:
                    start = stamp
            t = stamp - start if start is not None else 0.0
            if link_ok and last_heartbeat is not None and stamp - last_heartbeat > link_timeout_s:
                link_ok = False
                losses += 1
                events.append({"type": "link_lost", "vehicle_system": decoder.vehicle_system,
                               "silent_s": link_timeout_s, "t_s": last_heartbeat + link_timeout_s - start})
            heartbeats = counters.heartbeats
            sample = feed(msg)
            if counters.heartbeats != heartbeats:
                if out.vehicle_type is None:
                    out.vehicle_type, out.vehicle_autopilot = msg.type, msg.autopilot
                last_heartbeat = stamp
                if not link_ok:
                    link_ok = True
                    events.append({"type": "link_restored" if losses else "link_up",
                                   "vehicle_system": decoder.vehicle_system, "t_s": t})
            if decoder.events:
                for event in decoder.drain_events():
                    event["t_s"] = t
                    events.append(event)
            if sample is not None:
                sample["t_s"] = t
                if decoder.needs_origin:
                    sample[NO_ORIGIN] = True
                samples.append(sample)
                boot_s.append(msg.time_boot_ms * 1e-3 if msg_id == mavlink.MAVLINK_MSG_ID_ATTITUDE else t)
    finally:
        log.close()
    if out.frames == 0:
        raise TlogError("no MAVLink frames: not a MAVLink log")
    out.start_unix_s, out.end_unix_s = start, stamp
    out.origin, out.origin_source = decoder.origin, decoder.origin_source
    return out
