"""Third-party-like .tlogs written with pymavlink's own packing, and an independent count of their
sequence gaps (read straight off the bytes, not through pymavlink or our decoder).

`write_quad_tlog`: an ArduCopter quadcopter's flight as a ground station records it: the vehicle's
HEARTBEAT (MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_ARDUPILOTMEGA; modes STABILIZE, LOITER, AUTO), a GCS's
HEARTBEAT, ATTITUDE, GLOBAL_POSITION_INT (at 0,0 until the GPS has a fix), GPS_RAW_INT,
HOME_POSITION once there is a fix, SYS_STATUS, VFR_HUD, STATUSTEXT, and raw frames of ArduPilot's
message ids the common dialect does not have (150, 152, 158, 163, 165, 178, 193). Frames lost on the
way are left out (their sequence numbers skipped); a few frames get a flipped payload byte (bad CRC).
"""

from __future__ import annotations

import random
import struct
from pathlib import Path

from telemetry.mavlink.dialect import mavlink

ARDUPILOT_IDS = (150, 152, 158, 163, 165, 178, 193)
HOME = (-35.3632621, 149.1652374, 584.0)  # ArduPilot's SITL home (CMAC), lat, lon, alt
QUAD_MODES = (0, 5, 3)  # STABILIZE, LOITER, AUTO
_STAMP = struct.Struct(">Q")


class _Frames:
    def __init__(self) -> None:
        self.data = bytearray()

    def write(self, frame: bytes) -> None:
        self.data += frame


def _raw_frame(msg_id: int, seq: int, system: int, component: int, payload: bytes) -> bytes:
    """A MAVLink 2 frame of an id pymavlink's common dialect does not know (CRC without extra)."""
    head = bytes([0xFD, len(payload), 0, 0, seq, system, component]) + msg_id.to_bytes(3, "little")
    crc = mavlink.x25crc(head[1:] + payload).crc
    return head + payload + struct.pack("<H", crc)


def write_quad_tlog(path: Path, *, seconds: float = 120.0, start_unix_s: float = 1.6e9,
                    drop_every: int = 500, bad_crc_every: int = 3001, fix_after_s: float = 20.0,
                    silent: tuple[float, float] | None = None, unknown_period: int = 7,
                    seed: int = 7) -> dict[str, int]:
    """Write the log; returns what was written (frames, dropped, bad_crc, attitude). `silent`:
    (from_s, to_s) during which nothing is sent (a link gap, no sequence number used);
    `unknown_period`: each ArduPilot id is sent every this many 50 ms steps."""
    rng = random.Random(seed)
    vehicle_out, gcs_out = _Frames(), _Frames()
    vehicle = mavlink.MAVLink(vehicle_out, srcSystem=1, srcComponent=1)
    gcs = mavlink.MAVLink(gcs_out, srcSystem=255, srcComponent=190)
    counts = {"frames": 0, "dropped": 0, "bad_crc": 0, "attitude": 0}
    serial = 0
    home_sent = False
    with open(path, "wb") as out:
        def put(frames: _Frames, t: float, raw: bytes | None = None) -> None:
            nonlocal serial
            frame = bytes(frames.data) if raw is None else raw
            frames.data.clear()
            serial += 1
            if frames is vehicle_out and serial % drop_every == 0:
                counts["dropped"] += 1  # lost on the way: its seq is skipped
                return
            if frames is vehicle_out and serial % bad_crc_every == 0 and len(frame) > 14:
                frame = bytearray(frame)
                frame[11] ^= 0x5A  # one payload byte: the CRC no longer matches
                counts["bad_crc"] += 1
            out.write(_STAMP.pack(int((start_unix_s + t) * 1e6)) + bytes(frame))
            counts["frames"] += 1

        steps = int(seconds * 20)
        for step in range(steps):
            t = step / 20.0
            if silent is not None and silent[0] <= t < silent[1]:
                continue
            boot_ms = int(t * 1000) + 5000
            fixed = t >= fix_after_s
            north, east = 30.0 * (t / seconds), 20.0 * (t / seconds)
            lat = int((HOME[0] + north / 111_320.0) * 1e7) if fixed else 0
            lon = int((HOME[1] + east / 90_800.0) * 1e7) if fixed else 0
            if step % 20 == 0:
                mode = QUAD_MODES[int(t // 40) % len(QUAD_MODES)]
                vehicle.send(mavlink.MAVLink_heartbeat_message(
                    mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 81, mode, 4, 3))
                put(vehicle_out, t)
                gcs.send(mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID,
                                                           0, 0, 0, 3))
                put(gcs_out, t + 0.001)
                vehicle.send(mavlink.MAVLink_sys_status_message(0, 0, 0, 500, 12_100, -1, 80, 0, 0, 0, 0, 0, 0))
                put(vehicle_out, t + 0.002)
            if step % 5 == 0:
                vehicle.send(mavlink.MAVLink_attitude_message(boot_ms, 0.01, -0.02, 0.5 + t * 1e-3, 0, 0, 0))
                put(vehicle_out, t + 0.003)
                counts["attitude"] += 1
                vehicle.send(mavlink.MAVLink_global_position_int_message(
                    boot_ms, lat, lon, int((HOME[2] + 10) * 1000), 10_000, 25, 17, 0, 9000))
                put(vehicle_out, t + 0.004)
                vehicle.send(mavlink.MAVLink_vfr_hud_message(0.3, 0.3, 90, 40, 10.0, 0.0))
                put(vehicle_out, t + 0.005)
            if step % 10 == 0:
                vehicle.send(mavlink.MAVLink_gps_raw_int_message(
                    boot_ms * 1000, 3 if fixed else 1, lat, lon, int((HOME[2] + 10) * 1000), 90, 120, 30, 0,
                    10 if fixed else 3))
                put(vehicle_out, t + 0.006)
            if fixed and not home_sent and step % 20 == 10:
                vehicle.send(mavlink.MAVLink_home_position_message(
                    int(HOME[0] * 1e7), int(HOME[1] * 1e7), int(HOME[2] * 1000), 0, 0, 0, [1, 0, 0, 0], 0, 0, 0))
                put(vehicle_out, t + 0.007)
                home_sent = True
            if step % 600 == 300:
                vehicle.send(mavlink.MAVLink_statustext_message(mavlink.MAV_SEVERITY_INFO, b"EKF3 IMU0 is using GPS"))
                put(vehicle_out, t + 0.008)
            for index, msg_id in enumerate(ARDUPILOT_IDS):  # 20 a second between them, by default
                if (step + index) % unknown_period == 0:
                    payload = bytes(rng.randrange(256) for _ in range(rng.randrange(4, 30)))
                    seq, vehicle.seq = vehicle.seq, (vehicle.seq + 1) % 256
                    put(vehicle_out, t + 0.01 + index * 1e-3, _raw_frame(msg_id, seq, 1, 1, payload))
    return counts


def sequence_gaps(path: Path, system: int = 1) -> int:
    """Frames missing from `system`'s sequence numbers (per component), counted off the bytes:
    each record is an 8-byte timestamp and one frame whose length its header gives."""
    data = Path(path).read_bytes()
    last: dict[int, int] = {}
    gaps = 0
    pos = 0
    while pos + 8 + 8 <= len(data):
        magic = data[pos + 8]
        if magic == 0xFD:
            length = 12 + data[pos + 9] + (13 if data[pos + 10] & 1 else 0)
            seq, sys_id, comp = data[pos + 12], data[pos + 13], data[pos + 14]
        elif magic == 0xFE:
            length = 8 + data[pos + 9]
            seq, sys_id, comp = data[pos + 10], data[pos + 11], data[pos + 12]
        else:
            raise ValueError(f"no frame at byte {pos + 8}")
        if pos + 8 + length > len(data):
            break  # truncated
        if sys_id == system:
            if comp in last:
                gap = (seq - last[comp] - 1) & 0xFF
                if gap < 128:
                    gaps += gap
            last[comp] = seq
        pos += 8 + length
    return gaps
