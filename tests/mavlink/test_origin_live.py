"""A live vehicle without a configured origin: the station warns while GLOBAL_POSITION_INT cannot be
placed (lat/lon 0,0 before a fix is no position), and places it about the vehicle's first fix; a
quadcopter's mode reads by pymavlink's name. A real server, a real UDP port, pymavlink frames."""

from __future__ import annotations

import socket

from telemetry.mavlink.dialect import mavlink
from tests.waiting import wait_until

from .conftest import LiveServer, free_udp_port
from .tlogs import HOME


class _Vehicle:
    def __init__(self, sock: socket.socket, port: int) -> None:
        self.sock, self.port = sock, port
        self.mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        self.boot_ms = 0

    def send(self, msg) -> None:
        self.sock.sendto(msg.pack(self.mav), ("127.0.0.1", self.port))
        self.mav.seq = (self.mav.seq + 1) % 256

    def second(self, fixed: bool) -> None:
        """One second of a quadcopter's streams at 10 Hz (at 0,0 until `fixed`)."""
        lat, lon = (int((HOME[0] + 2e-4) * 1e7), int(HOME[1] * 1e7)) if fixed else (0, 0)
        self.send(mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                                    81, 5, 4, 3))
        for _ in range(10):
            self.boot_ms += 100
            self.send(mavlink.MAVLink_attitude_message(self.boot_ms, 0, 0, 0, 0, 0, 0))
            self.send(mavlink.MAVLink_global_position_int_message(self.boot_ms, lat, lon, 600_000, 5_000, 0, 0, 0, 0))
        if fixed:
            self.send(mavlink.MAVLink_gps_raw_int_message(self.boot_ms * 1000, 3, int(HOME[0] * 1e7),
                                                          int(HOME[1] * 1e7), 595_000, 90, 120, 0, 0, 10))


def test_no_origin_warns_until_the_first_fix_places_the_vehicle(tmp_path):
    port = free_udp_port()
    with LiveServer(tmp_path) as server, server.client() as api, \
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        r = api.post("/api/session", json={"source": "mavlink", "url": f"udpin:127.0.0.1:{port}",
                                           "vehicle_system": 1})
        assert r.status_code == 201, r.text
        vehicle = _Vehicle(sock, port)

        def warned(fixed: bool, want: bool):
            vehicle.second(fixed)
            status = api.get("/api/session").json()
            return (any(w.startswith("no origin") for w in status["warnings"]) == want) and status

        status = wait_until(lambda: warned(False, True), 20, "the no-origin warning")
        assert status["mode"] == "other:LOITER"
        status = wait_until(lambda: warned(True, False), 20, "the no-origin warning to clear after the fix")
        flight_id = status["flight_id"]
        assert api.delete("/api/session").status_code == 200
        flight = api.get(f"/api/flights/{flight_id}").json()
        origins = [e["data"] for e in flight["events"] if e["kind"] == "origin"]
        assert [o["source"] for o in origins] == ["first_fix"]
        assert origins[0]["lat_deg"] == HOME[0]
        rows = api.get(f"/api/flights/{flight_id}/log.csv", params={"columns": "t_s,north_m,east_m"}).text
    placed = [line.split(",") for line in rows.splitlines()[1:] if line.split(",")[1]]
    assert placed and all(abs(float(n) - 22.2) < 1.0 and abs(float(e)) < 0.5 for _, n, e in placed)
