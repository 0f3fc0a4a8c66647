"""The operator's commands to a live vehicle (the stand-in vehicle over UDP on 127.0.0.1):
closed_loop setpoints keep streaming, a mode change does not wait behind a stalled upload, a
refused mission changes nothing, a busy port and a deleted flight's link recording are handled."""

from __future__ import annotations

import contextlib
import socket
from concurrent.futures import ThreadPoolExecutor

import pytest
from websockets.sync.client import connect

from tests.waiting import wait_until

from .conftest import LiveServer, StandInVehicle, free_udp_port

WAYPOINTS = [[0.0, 0.0, -2.0], [20.0, 0.0, -2.0]]


def _live_session(server: LiveServer, api, port: int, vehicle: StandInVehicle | None = None
                  ) -> tuple[StandInVehicle, int]:
    vehicle = (vehicle or StandInVehicle(f"udpout:127.0.0.1:{port}")).start()
    r = api.post("/api/session", json={"source": "mavlink", "url": f"udpin:127.0.0.1:{port}"})
    assert r.status_code == 201, r.text
    wait_until(lambda: api.get("/api/session").json()["link"]["link_ok"], 10, "the link up")
    return vehicle, r.json()["flight_id"]


def test_closed_loop_setpoints_keep_streaming_and_a_refused_mission_changes_nothing(tmp_path):
    with LiveServer(tmp_path) as server, server.client() as api:
        vehicle, flight_id = _live_session(server, api, free_udp_port())
        try:
            assert api.put("/api/session/mode", json={"mode": "closed_loop"}).status_code == 200
            before = len(vehicle.setpoints)
            assert api.put("/api/session/setpoints", json={"u_mps": 0.8, "height_m": 4.0}).status_code == 200
            # a vehicle's setpoint failsafe (1 s) would have held it by 2 s of its clock: they keep coming
            arrived = wait_until(lambda: (a := vehicle.setpoints[before:]) and a[-1][0] - a[0][0] >= 2.0 and a,
                                 10, "2 s of setpoints at the vehicle")
            gaps = [b - a for (a, _), (b, _) in zip(arrived, arrived[1:])]
            assert len(arrived) >= 10 and max(gaps) < 1.0, max(gaps)  # never a second without one
            assert arrived[-1][1] == pytest.approx({"u_mps": 0.8, "height_m": 4.0})  # REAL32
            with connect(f"{server.ws_url}/ws/control?token={server.token}") as control:
                control.recv(timeout=5)
                control.send('{"yaw_rate_dps": 10}')
                assert "yaw_rate_dps" in control.recv(timeout=5)  # said, not dropped silently

            first = api.post("/api/missions", json={"name": "A", "waypoints": WAYPOINTS}).json()["id"]
            assert api.post("/api/session/mission", json={"mission_id": first}).status_code == 200
            heard: list[str] = []

            def deaf(msg, now) -> bool:  # it hears the mission protocol, and does not answer
                if not msg.get_type().startswith("MISSION"):
                    return False
                heard.append(msg.get_type())
                return True
            vehicle.endpoint.missions.handle = deaf
            second = api.post("/api/missions", json={"name": "B", "waypoints": WAYPOINTS[::-1]}).json()["id"]
            with ThreadPoolExecutor(1) as pool:
                pending = pool.submit(api.post, "/api/session/mission", json={"mission_id": second})
                wait_until(lambda: "MISSION_COUNT" in heard, 10, "the upload to start")
                # an emergency mode change does not wait behind the upload (its tries take 9 s)
                assert api.put("/api/session/mode", json={"mode": "idle"}).status_code == 200
                assert not pending.done(), "the mode change waited for the upload to give up"
                r = pending.result(timeout=30)
            assert r.status_code == 409 and "timed out" in r.text
            assert api.get("/api/session").json()["mission"]["name"] == "A"  # the old mission stays
            assert api.get(f"/api/flights/{flight_id}").json()["mission_name"] == "A"
            assert api.put("/api/session/mode", json={"mode": "waypoint"}).status_code == 200  # flies A
        finally:
            api.delete("/api/session")
            vehicle.stop()
        tlog = tmp_path / "tlogs" / f"flight-{flight_id}.tlog"
        assert tlog.is_file() and api.delete(f"/api/flights/{flight_id}").status_code == 204
        assert not tlog.exists()  # a later flight may get this id: no other flight's recording
        assert not list((tmp_path / "tlogs").glob("pending-*"))


def test_a_udp_port_another_ground_station_listens_on_is_refused(tmp_path):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as other:  # as pymavlink and MAVProxy bind
        other.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        other.bind(("127.0.0.1", 0))
        port = other.getsockname()[1]
        with LiveServer(tmp_path) as server, server.client() as api:
            r = api.post("/api/session", json={"source": "mavlink", "url": f"udpin:127.0.0.1:{port}"})
            assert r.status_code == 422 and "url" in r.text and "in use" in r.text
            r = api.post("/api/session", json={"source": "mavlink", "url": f"udpin:127.0.0.1:{port}",
                                               "signing_key": ""})
            assert r.status_code == 422 and "signing_key" in r.text
            r = api.post("/api/session", json={"source": "mavlink", "url": f"udpin:[::1]:{port}"})
            assert r.status_code == 422 and "url" in r.text and "IPv4" in r.text
            assert api.get("/api/session").json()["active"] is False
            assert not list((tmp_path / "tlogs").glob("pending-*"))  # no recording left behind


def test_a_vehicle_heard_after_the_start_gives_the_flight_its_gains(tmp_path):
    port = free_udp_port()
    with LiveServer(tmp_path) as server, server.client() as api:
        r = api.post("/api/session", json={"source": "mavlink", "url": f"udpin:127.0.0.1:{port}"})
        assert r.status_code == 201, r.text  # nobody there yet: the field's usual order
        flight_id = r.json()["flight_id"]
        assert api.get(f"/api/flights/{flight_id}").json()["gains"] == {}
        vehicle = StandInVehicle(f"udpout:127.0.0.1:{port}").start()
        try:
            gains = wait_until(lambda: api.get(f"/api/flights/{flight_id}").json()["gains"], 10,
                               "the flight's gains from the vehicle heard late")
            assert gains and api.get(f"/api/flights/{flight_id}").json()["gains"]["height"]["P"] == 0.7
        finally:
            api.delete("/api/session")
            vehicle.stop()


class ClampingVehicle(StandInVehicle):
    """A vehicle that keeps the parameter `name` at most `most`, whatever it is asked."""

    def __init__(self, url: str, name: str, most: float) -> None:
        super().__init__(url)
        self.clamped, self.most = name, most

    def _set_param(self, name: str, value: float) -> float:
        return super()._set_param(name, min(value, self.most) if name == self.clamped else value)


@contextlib.contextmanager
def _clamping_session(tmp_path, name: str, most: float):
    """A server flying a vehicle that clamps `name` to `most`: (api, vehicle), stopped after."""
    port = free_udp_port()
    with LiveServer(tmp_path) as server, server.client() as api:
        vehicle, _ = _live_session(server, api, port, ClampingVehicle(f"udpout:127.0.0.1:{port}", name, most))
        try:
            yield api, vehicle
        finally:
            api.delete("/api/session")
            vehicle.stop()


def test_a_value_the_vehicle_clamps_is_shown_as_the_vehicles(tmp_path):
    with _clamping_session(tmp_path, "LLC_HGT_P", 0.4) as (api, _):
        r = api.put("/api/session/gains", json={"height": {"P": 0.5}})
        assert r.status_code == 409 and "keeps 0.4" in r.text
        assert api.get("/api/session/gains").json()["gains"]["height"]["P"] == 0.4  # not the 0.7 before


def test_a_gain_update_the_vehicle_refuses_in_part_is_undone_on_it(tmp_path):
    with _clamping_session(tmp_path, "LLC_HGT_I", 0.06) as (api, vehicle):
        r = api.put("/api/session/gains", json={"height": {"P": 0.6, "I": 0.1}})
        assert r.status_code == 409 and "LLC_HGT_I" in r.text
        assert vehicle.gains.gain("height", "P") == pytest.approx(0.7)  # P set, then set back
        assert api.get("/api/session/gains").json()["gains"]["height"]["P"] == pytest.approx(0.7)


def test_a_reboot_faster_than_the_link_timeout_is_noticed_and_the_lost_gains_shown(tmp_path):
    port = free_udp_port()
    with LiveServer(tmp_path) as server, server.client() as api:
        vehicle, flight_id = _live_session(server, api, port)
        try:
            assert api.put("/api/session/gains", json={"height": {"P": 0.5}}).status_code == 200
            # the sample it closes: ATTITUDE with the boot clock (20 ms a tick), the 76th at 1.5 s at least
            wait_until(lambda: api.get("/api/session").json()["samples"] >= 76, 10,
                       "the ground station to hear the vehicle's boot clock pass 1.5 s")
            vehicle.stop()
            vehicle = StandInVehicle(f"udpout:127.0.0.1:{port}").start()  # back at once, unsaved gains gone

            def kinds() -> list[str]:
                return [e["kind"] for e in api.get(f"/api/flights/{flight_id}").json()["events"]]
            wait_until(lambda: "params_changed" in kinds(), 10, "the params_changed event")
            events = api.get(f"/api/flights/{flight_id}").json()["events"]
            reboot = next(e for e in events if e["kind"] == "reboot")
            assert reboot["data"]["level"] == "warning" and reboot["data"]["before_s"] > 1.0
            changed = next(e for e in events if e["kind"] == "params_changed")["data"]["changed"]
            assert changed == {"LLC_HGT_P": {"old": 0.5, "new": 0.7}}
            assert api.get("/api/session/gains").json()["gains"]["height"]["P"] == 0.7
            link = api.get("/api/session").json()["link"]
            assert link["link_losses"] == 0 and link["counters"]["reboots"] == 1
        finally:
            api.delete("/api/session")
            vehicle.stop()
