"""Seeded garbage into the ground station's real UDP port: the relay goes on, the counters add up."""

from __future__ import annotations

import fcntl
import random
import socket
import struct
import termios

import pytest

from telemetry.mavlink.dialect import mavlink
from telemetry.mavlink.link import MavlinkLink
from tests.waiting import wait_until

from .conftest import free_udp_port

DATAGRAMS = 4000
BURST = 20  # datagrams sent before waiting for the link to have read them (a bounded, radio-like rate)


def read_everything(link: MavlinkLink) -> None:
    """Wait until the link's UDP socket holds nothing more: what was sent was read, none dropped
    by the kernel for a full receive buffer (FIONREAD: the size of the next datagram waiting)."""
    def drained() -> bool:
        return struct.unpack("i", fcntl.ioctl(link._conn.fd, termios.FIONREAD, b"\0" * 4))[0] == 0
    wait_until(drained, 10, "the link to read the datagrams sent", interval_s=0.001)


def every_vehicle_frame_accounted(counters, vehicle: _Frames, timeout_s: float = 10.0) -> dict:
    """Wait until every frame of `vehicle` was read or counted lost (the last one sent is a vehicle
    frame: nothing else is read after it); the link's counters then."""
    return wait_until(lambda: (c := counters())["decoded"] + c["ignored"] + c["vehicle_unknown"] + c["drops"]
                      == vehicle.sent and c,
                      timeout_s, f"the {vehicle.sent} vehicle frames read or counted lost")


class _Frames:
    """Packs frames of one system with its own running sequence number."""

    def __init__(self, system: int) -> None:
        self.mav = mavlink.MAVLink(None, srcSystem=system, srcComponent=1)
        self.sent = 0

    def next(self, rng: random.Random) -> bytes:
        if self.sent % 50 == 0:
            msg = mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_AIRSHIP, 0, 1, 2, 4, 3)
        else:
            msg = mavlink.MAVLink_attitude_message(self.sent, rng.uniform(-1, 1), 0.1, 0.2, 0, 0, 0)
        frame = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        self.sent += 1
        return frame


@pytest.mark.parametrize("seed", [1, 2])
def test_garbage_never_stops_the_relay(seed):
    rng = random.Random(seed)
    port = free_udp_port()
    samples = []
    vehicle, other = _Frames(1), _Frames(42)  # damaged frames are the vehicle's, lost on the way
    with MavlinkLink(f"udpin:127.0.0.1:{port}", vehicle_system=1, on_sample=samples.append) as link, \
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        kinds = {"valid": 0, "random": 0, "truncated": 0, "mutated": 0, "other": 0}
        for n in range(DATAGRAMS):
            kind = rng.choices(list(kinds), weights=(4, 1, 1, 1, 2))[0]
            kinds[kind] += 1
            if kind == "valid":
                data = vehicle.next(rng)
            elif kind == "other":
                data = other.next(rng)
            elif kind == "random":
                data = rng.randbytes(rng.randint(1, 300))
            elif kind == "truncated":
                frame = vehicle.next(rng)
                data = frame[:rng.randint(1, len(frame) - 1)]
            else:
                frame = bytearray(vehicle.next(rng))
                for _ in range(rng.randint(1, 3)):
                    frame[rng.randrange(len(frame))] ^= 1 << rng.randrange(8)
                data = bytes(frame)
            sock.sendto(data, ("127.0.0.1", port))
            if n % BURST == BURST - 1:
                read_everything(link)
        # then clean traffic again: samples must keep coming
        before = len(samples)
        for _ in range(60):
            sock.sendto(vehicle.next(rng), ("127.0.0.1", port))
        wait_until(lambda: len(samples) >= before + 40, 5, "40 samples of the clean traffic after the garbage")
        c = every_vehicle_frame_accounted(lambda: link.status()["counters"], vehicle)
    assert all(count > 0 for count in kinds.values()), kinds
    vehicle_frames = c["decoded"] + c["ignored"]  # a damaged id outside the dialect: vehicle_unknown
    assert vehicle_frames + c["vehicle_unknown"] + c["drops"] == vehicle.sent  # arrived or counted lost
    assert c["messages"] == vehicle_frames + c["other_system"]
    assert 0 < c["other_system"] <= other.sent
    assert c["bad_crc"] > 0 and c["bad_data"] > 0
    assert c["read_errors"] == 0


@pytest.mark.slow
def test_server_port_survives_garbage_and_reports_counters(tmp_path):
    """The same seeded garbage into a running server's MAVLink port: it keeps relaying samples and
    GET /api/session shows counters that add up."""
    from .conftest import LiveServer

    rng = random.Random(7)
    port = free_udp_port()
    vehicle, other = _Frames(1), _Frames(42)
    with LiveServer(tmp_path) as server, server.client() as api, \
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        r = api.post("/api/session", json={"source": "mavlink", "url": f"udpin:127.0.0.1:{port}",
                                           "vehicle_system": 1})
        assert r.status_code == 201, r.text
        link = server.app.state.runtime.current().source.mav
        for n in range(DATAGRAMS):
            roll = rng.random()
            if roll < 0.4:
                data = vehicle.next(rng)
            elif roll < 0.6:
                data = other.next(rng)
            elif roll < 0.8:
                data = rng.randbytes(rng.randint(1, 300))
            else:
                frame = bytearray(vehicle.next(rng))
                frame[rng.randrange(len(frame))] ^= 0xFF
                data = bytes(frame[:rng.randint(1, len(frame))])
            sock.sendto(data, ("127.0.0.1", port))
            if n % BURST == BURST - 1:
                read_everything(link)
        before = api.get("/api/session").json()["samples"]
        for _ in range(50):
            sock.sendto(vehicle.next(rng), ("127.0.0.1", port))
        wait_until(lambda: api.get("/api/session").json()["samples"] >= before + 40, 5,
                   "40 samples of the clean traffic after the garbage")
        c = every_vehicle_frame_accounted(lambda: api.get("/api/session").json()["link"]["counters"], vehicle)
        assert c["decoded"] + c["ignored"] + c["vehicle_unknown"] + c["drops"] == vehicle.sent
        assert c["messages"] == c["decoded"] + c["ignored"] + c["other_system"] + c["before_vehicle"]
        assert c["bad_crc"] > 0 and c["bad_data"] > 0 and 0 < c["other_system"] <= other.sent
        assert api.delete("/api/session").status_code == 200
