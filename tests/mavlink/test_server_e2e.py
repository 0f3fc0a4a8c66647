"""End to end: the ground-station server against the SITL over UDP on 127.0.0.1.

Telemetry reaches the WebSocket and the database; gains travel as PARAM_SET and come back
confirmed; a joystick setpoint reaches the vehicle as MANUAL_CONTROL; a stored mission flown by
REST reaches the vehicle by the mission protocol and is flown; stopping the SITL raises link loss
and starting it again recovers; the flight's .tlog reads back with pymavlink.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest
from websockets.sync.client import connect

from server.db.models import Mission
from telemetry.mavlink.dialect import mavutil
from tests.waiting import wait_until

from .conftest import LiveServer, free_udp_port

REPO = Path(__file__).resolve().parents[2]
WAYPOINTS = [[0.0, 0.0, -2.0], [40.0, 0.0, -3.0], [40.0, 40.0, -3.0]]


def start_sitl(port: int, *extra: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "cli.main", "sitl", "--mavlink", f"udpout:127.0.0.1:{port}", *extra],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def stop_sitl(proc: subprocess.Popen) -> str:
    proc.terminate()
    out, _ = proc.communicate(timeout=20)
    return out


def receive(ws, predicate, timeout_s: float = 10.0) -> dict:
    """The first WebSocket message for which `predicate` holds."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        msg = json.loads(ws.recv(timeout=max(deadline - time.monotonic(), 0.01)))
        if predicate(msg):
            return msg
    raise AssertionError("no such message in time")


@pytest.mark.slow
def test_server_flies_the_sitl_over_mavlink(tmp_path):
    port = free_udp_port()
    sitl = start_sitl(port)
    try:
        with LiveServer(tmp_path) as server, server.client() as api, \
                connect(f"{server.ws_url}/ws/telemetry") as ws:
            r = api.post("/api/session", json={"source": "mavlink", "url": f"udpin:127.0.0.1:{port}"})
            assert r.status_code == 201, r.text
            flight_id = r.json()["flight_id"]
            wait_until(lambda: sitl.poll() is not None or api.get("/api/session").json()["link"]["link_ok"], 90,
                       "the link up (or the SITL ended)")
            assert sitl.poll() is None, sitl.communicate()[1]
            assert api.get("/api/session").json()["link"]["vehicle_system"] == 1

            # telemetry at the WebSocket, with the flight-log names
            first = receive(ws, lambda m: m["type"] == "sample")
            assert {"height_m", "yaw_deg", "thrust1_cmd_n", "mode"} <= set(first)
            for _ in range(50):  # a second of the vehicle's 50 Hz, each closing a sample
                receive(ws, lambda m: m["type"] == "sample")

            # gains as parameters, confirmed by the vehicle
            assert api.get("/api/session/gains").json()["gains"]["height"]["P"] == pytest.approx(0.7)
            r = api.put("/api/session/gains", json={"height": {"P": 0.5}})
            assert r.status_code == 200, r.text
            assert r.json()["gains"]["height"]["P"] == pytest.approx(0.5)
            assert api.put("/api/session/gains", json={"height": {"P": 99}}).status_code == 422

            # joystick -> MANUAL_CONTROL -> the vehicle's setpoints
            assert api.put("/api/session/mode", json={"mode": "closed_loop"}).status_code == 200, r.text
            with connect(f"{server.ws_url}/ws/control?token={server.token}") as control:
                deadline = time.monotonic() + 10
                while True:  # the operator's stick, once a sample, until the vehicle flies its setpoints
                    control.send(json.dumps({"yaw_deg": 20.0, "u_mps": 0.5, "height_m": 3.0}))
                    sample = receive(ws, lambda m: m["type"] == "sample")
                    if sample["u_d_mps"] is not None and abs(sample["u_d_mps"] - 0.5) < 0.01:
                        break
                    assert time.monotonic() < deadline, "the joystick's setpoints not flown within 10 s"
                assert sample["height_d_m"] == pytest.approx(3.0, abs=0.02)
                assert sample["yaw_d_deg"] == pytest.approx(20.0, abs=0.2)

            # a stored mission, flown by REST: mission protocol, then waypoint mode
            with server.app.state.sessionmaker() as db, db.begin():
                mission = Mission(name="square", waypoints=WAYPOINTS, guidance={}, origin=None)
                db.add(mission)
                db.flush()
                mission_id = mission.id
            r = api.post("/api/session/mission", json={"mission_id": mission_id})
            assert r.status_code == 200, r.text
            sample = receive(ws, lambda m: m["type"] == "sample" and m["mode"] == "waypoint"
                             and m["wp_index"] == 1)
            north = sample["north_m"]
            later = receive(ws, lambda m: m["type"] == "sample" and m["t_s"] > sample["t_s"] + 4.0)
            assert later["north_m"] > north + 1.0  # flying the first wayline, northward

            # link loss and recovery
            output = stop_sitl(sitl)
            assert "'manual_control': " in output and "'manual_control': 0," not in output
            assert "'missions_completed': 1" in output
            lost = receive(ws, lambda m: m["type"] == "event" and m["kind"] == "link_lost", 8.0)
            assert "link lost" in lost["data"]["message"]
            assert api.get("/api/session").json()["link"]["link_ok"] is False
            sitl = start_sitl(port)
            receive(ws, lambda m: m["type"] == "event" and m["kind"] == "link_restored", 90.0)
            assert api.get("/api/session").json()["link"]["link_losses"] == 1

            assert api.delete("/api/session").status_code == 200
            csv = api.get(f"/api/flights/{flight_id}/log.csv").text.splitlines()
            assert csv[0].startswith("t_s,mode,") and len(csv) > 200
            r = api.get(f"/api/flights/{flight_id}/link.tlog")
            assert r.status_code == 200
            (tmp_path / "down.tlog").write_bytes(r.content)
            assert api.get("/api/flights/999999/link.tlog").status_code == 404
        log = mavutil.mavlink_connection(str(tmp_path / "down.tlog"))
        kinds = {}
        while (msg := log.recv_match()) is not None:
            kinds[msg.get_type()] = kinds.get(msg.get_type(), 0) + 1
        assert kinds["ATTITUDE"] > 200 and kinds["PARAM_SET"] >= 1 and kinds["MISSION_ITEM_INT"] == 3
        assert kinds["MANUAL_CONTROL"] >= 10 and kinds["HEARTBEAT"] > 10
    finally:
        if sitl.poll() is None:
            stop_sitl(sitl)
