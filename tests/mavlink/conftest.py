"""A MAVLink vehicle on 127.0.0.1 for the link tests: the real VehicleEndpoint in a thread,
flying a kinematic stand-in (a steady circle) with the controller's real gain set as parameters."""

from __future__ import annotations

import math
import socket
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import pytest

from control.gains import GainSet
from control.guidance import GuidanceConfig
from telemetry.columns import COLUMNS
from telemetry.mavlink.dialect import DIALECT, mavutil  # mavutil after MAVLINK20 is set
from telemetry.mavlink.mission import MissionItem
from telemetry.mavlink.params import gains_update, params_from_gains
from telemetry.mavlink.vehicle import VehicleEndpoint, VehicleHandlers
from tests.waiting import wait_until

ORIGIN = (45.5, -73.6, 30.0)


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextmanager
def running_sitl(origin: tuple[float, float, float], heartbeat_timeout_s: float) -> Iterator[tuple[Any, Any]]:
    """The real SitlVehicle in real time on its own thread, and a pymavlink ground station (MAVLink 2,
    the project's dialect) listening on 127.0.0.1 for it; both closed at the end."""
    from flight.sitl import SitlVehicle

    port = free_udp_port()
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, dialect=DIALECT)
    vehicle = SitlVehicle(f"udpout:127.0.0.1:{port}", origin=origin)
    stop = threading.Event()
    thread = threading.Thread(target=vehicle.run, args=(stop,), daemon=True)
    thread.start()
    try:
        assert gcs.wait_heartbeat(timeout=heartbeat_timeout_s) is not None
        yield vehicle, gcs
    finally:
        stop.set()
        thread.join(timeout=10)
        vehicle.close()
        gcs.close()


def circle_sample(t: float, mode: str) -> dict[str, Any]:
    sample = dict.fromkeys(COLUMNS, 0.0)
    sample.update(t_s=t, mode=mode, north_m=10 * math.cos(t / 5), east_m=10 * math.sin(t / 5),
                  down_m=-4.0, height_m=4.0, yaw_deg=math.degrees(t / 5) % 360 - 180, wp_index=None,
                  gps_sats=None, battery_cpu_v=5.0, battery_motor_v=11.1)
    return sample


class StandInVehicle:
    """The endpoint plus a recorded controller: mode, gains, setpoints, mission; and what it has sent:
    `ticks_sent` 50 Hz ticks of telemetry (ATTITUDE closes each), `heartbeats_sent` HEARTBEATs."""

    def __init__(self, url: str, *, secret_key: bytes | None = None, silent_missions: bool = False):
        self.mode = "idle"
        self.gains = GainSet.preset()
        self.guidance = GuidanceConfig()
        self.setpoints: list[tuple[float, dict[str, float]]] = []
        self.missions: list[list[MissionItem]] = []
        self.silent_missions = silent_missions
        handlers = VehicleHandlers(params=self._params, set_param=self._set_param,
                                   set_mode=self._set_mode, setpoints=self._setpoints,
                                   mission=self.missions.append)
        self.endpoint = VehicleEndpoint(url, handlers, origin=ORIGIN, secret_key=secret_key)
        if silent_missions:
            self.endpoint.missions.handle = lambda msg, now: msg.get_type().startswith("MISSION")
        self.ticks_sent = 0
        self.heartbeats_sent = 0
        send = self.endpoint.send

        def counted_send(msg: Any) -> None:
            if msg.get_type() == "HEARTBEAT":
                self.heartbeats_sent += 1
            send(msg)
        self.endpoint.send = counted_send
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _params(self) -> dict[str, float]:
        return params_from_gains({**self.gains.as_dict(), "guidance": self.guidance.model_dump()})

    def _set_param(self, name: str, value: float) -> float:
        update = gains_update(name, value)
        if "guidance" in update:
            self.guidance = self.guidance.updated(update["guidance"])
        else:
            self.gains = self.gains.updated(update)
        return value

    def _set_mode(self, mode: str) -> bool:
        if mode.startswith("mode_"):
            return False
        self.mode = mode
        return True

    def _setpoints(self, setpoints: dict[str, float], now: float) -> None:
        self.setpoints.append((now, setpoints))

    def _run(self) -> None:
        tick = 0
        start = time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            self.endpoint.poll(now)
            self.ticks_sent = tick + 1  # counted before it is sent: never fewer than the samples heard
            self.endpoint.send_telemetry(circle_sample(tick * 0.02, self.mode), tick)
            tick += 1
            self._stop.wait(max(0.0, start + tick * 0.02 - time.monotonic()))

    def start(self) -> StandInVehicle:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)
        self.endpoint.close()


@pytest.fixture
def udp_pair():
    """(vehicle URL, ground-station URL) on a free 127.0.0.1 port: the GCS listens."""
    port = free_udp_port()
    return f"udpout:127.0.0.1:{port}", f"udpin:127.0.0.1:{port}"


class FakeClock:
    """A MavlinkLink's clock in a test: it moves only when the test advances it. `settle()` waits
    until the link's timer thread has gone round at the new time (it reads the clock once a round,
    10 ms of real time apart: a second reading means the round of the first one is done)."""

    TIMER_THREAD = "mavlink-timer"

    def __init__(self, now: float = 1000.0) -> None:
        self.now = now
        self._timer_reads = 0
        self._changed = threading.Condition()

    def __call__(self) -> float:
        with self._changed:
            if threading.current_thread().name == self.TIMER_THREAD:
                self._timer_reads += 1
                self._changed.notify_all()
            return self.now

    def advance(self, seconds: float) -> None:
        with self._changed:
            self.now += seconds
            self._timer_reads = 0

    def settle(self, timeout_s: float = 5.0) -> None:
        with self._changed:
            if not self._changed.wait_for(lambda: self._timer_reads >= 2, timeout_s):
                raise AssertionError(f"the link's timer did not go round within {timeout_s:g} s "
                                     f"(is the link started, with this clock?)")

    def step(self, seconds: float) -> None:
        """Advance, and let the link's timer act at the new time."""
        self.advance(seconds)
        self.settle()


class TimerRounds:
    """Counts the rounds of a running MavlinkLink's timer (its 10 ms loop reads the link's clock once
    a round, twice while it streams guidance setpoints): `wait(n)` waits for n more readings, the
    means to see that something does not happen in the timer's next rounds. The clock is kept."""

    def __init__(self, link: Any) -> None:
        self._clock = link.clock
        self.reads = 0
        link.clock = self

    def __call__(self) -> float:
        if threading.current_thread().name == FakeClock.TIMER_THREAD:
            self.reads += 1
        return self._clock()

    def wait(self, n: int, timeout_s: float = 10.0) -> None:
        target = self.reads + n
        wait_until(lambda: self.reads >= target, timeout_s, f"{n} more rounds of the link's timer")


class LiveServer:
    """The ground-station app on uvicorn, on its own thread, on a free 127.0.0.1 port."""

    def __init__(self, data_dir, token: str = "mavlink-test-token") -> None:
        import uvicorn

        from server.app import create_app
        from server.settings import Settings

        self.token = token
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        port = self.sock.getsockname()[1]
        self.app = create_app(Settings(data_dir=data_dir, token=token), port=port)
        self.url, self.ws_url = f"http://127.0.0.1:{port}", f"ws://127.0.0.1:{port}"
        self._server = uvicorn.Server(uvicorn.Config(self.app, log_level="warning", lifespan="on"))
        self._thread = threading.Thread(target=self._server.run, kwargs={"sockets": [self.sock]}, daemon=True)

    def __enter__(self) -> "LiveServer":
        self._thread.start()
        wait_until(lambda: self._server.started or not self._thread.is_alive(), 60, "the server to start")
        if not self._thread.is_alive():
            raise RuntimeError("the server's thread ended before it started")
        return self

    def __exit__(self, *exc: Any) -> None:
        self._server.should_exit = True
        self._thread.join(30)

    def client(self):
        import httpx

        return httpx.Client(base_url=self.url, headers={"Authorization": f"Bearer {self.token}"}, timeout=30)
