"""The raw link as a .tlog: each frame preceded by its arrival time, as MAVProxy and QGroundControl
write them (8-byte big-endian microseconds since the Unix epoch, then the MAVLink frame), so that
pymavlink's `mavlogdump.py` and `mavutil.mavlink_connection(path)` read it back."""

from __future__ import annotations

import struct
import threading
import time
from pathlib import Path

_STAMP = struct.Struct(">Q")


class TlogWriter:
    """Append frames to a .tlog file; safe to call from several threads."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._file = open(self.path, "ab")
        self._lock = threading.Lock()
        self.frames = 0

    def write(self, frame: bytes, unix_time_s: float | None = None) -> None:
        stamp = _STAMP.pack(int((time.time() if unix_time_s is None else unix_time_s) * 1e6))
        with self._lock:
            if self._file.closed:
                return
            self._file.write(stamp + frame)
            self.frames += 1

    def flush(self) -> None:
        with self._lock:
            if not self._file.closed:
                self._file.flush()

    def close(self) -> None:
        with self._lock:
            self._file.close()
