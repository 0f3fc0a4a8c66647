"""/ws/telemetry and /ws/control against a real server, and the hub's slow-client rules."""

from __future__ import annotations

import asyncio
import json
import time
from types import SimpleNamespace

import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from server.runtime import hub as hub_module
from server.runtime.hub import CLOSE_TOO_SLOW, Hub
from telemetry.columns import COLUMNS
from tests.waiting import wait_until

from .conftest import TOKEN


def _messages(ws, n: int, kind: str = "sample", timeout: float = 10.0) -> list[dict]:
    out, deadline = [], time.monotonic() + timeout
    while len(out) < n:
        msg = json.loads(ws.recv(timeout=max(0.01, deadline - time.monotonic())))
        if msg["type"] == kind:
            out.append(msg)
    return out


def test_telemetry_streams_every_sample_with_the_flight_log_fields(server, sim):
    with connect(f"{server.ws_url}/ws/telemetry") as ws:
        hello = json.loads(ws.recv(timeout=5))
        assert hello["type"] == "hello" and hello["columns"] == list(COLUMNS)
        samples = _messages(ws, 100)
    assert all(set(COLUMNS) <= set(s) for s in samples)
    seqs = [s["seq"] for s in samples]
    assert seqs == list(range(seqs[0], seqs[0] + 100))  # no gaps for a client that keeps up
    assert all(s["flight_id"] == sim["flight_id"] for s in samples)
    ages = sorted(time.time() - s["t_wall"] for s in samples[-10:])
    assert ages[-1] < 1.0


def test_events_arrive_as_typed_messages(server, api, sim):
    with connect(f"{server.ws_url}/ws/telemetry") as ws:
        ws.recv(timeout=5)
        api.put("/api/session/mode", json={"mode": "closed_loop"})
        event = _messages(ws, 1, kind="event")[0]
    assert event["kind"] == "mode" and event["data"]["to"] == "closed_loop"
    assert event["operator"] == "admin" and event["flight_id"] == sim["flight_id"]


def test_control_needs_the_token(server, sim):
    with connect(f"{server.ws_url}/ws/control") as ws, pytest.raises(ConnectionClosed) as closed:
        ws.recv(timeout=5)
    assert closed.value.rcvd.code == 4401 and "token" in closed.value.rcvd.reason


def test_joystick_setpoints_reach_the_controller_and_the_failsafe_takes_over_when_they_stop(server, api, sim):
    api.put("/api/session/mode", json={"mode": "closed_loop", "setpoints": {"height_m": 1.0}})
    with connect(f"{server.ws_url}/ws/telemetry") as telemetry:
        with connect(f"{server.ws_url}/ws/control?token={TOKEN}") as control:
            assert json.loads(control.recv(timeout=5))["type"] == "hello"
            control.send(json.dumps({"yaw_deg": 42, "u_mps": 0.5}))
            control.send("{not json")
            assert json.loads(control.recv(timeout=5))["type"] == "error"
            control.send(json.dumps({"u_mps": float("nan")}))  # Python writes the NaN literal
            error = json.loads(control.recv(timeout=5))
            assert error["type"] == "error" and error["detail"].startswith("u_mps")
            control.send(b"\x01\x02")  # a binary frame: answered, and the channel stays open
            error = json.loads(control.recv(timeout=5))
            assert error["type"] == "error" and "binary" in error["detail"]
            samples = wait_until(lambda: [s for s in _messages(telemetry, 5) if s["yaw_d_deg"] == pytest.approx(42)],
                                 10, "samples with the yaw setpoint sent over /ws/control")
            assert samples[-1]["u_d_mps"] == pytest.approx(0.5)
        failsafe = _messages(telemetry, 1, kind="event", timeout=5)  # the stick went quiet
    while failsafe[0]["kind"] != "failsafe":
        failsafe = _messages(telemetry, 1, kind="event", timeout=5)
    assert failsafe[0]["data"]["timeout_s"] == 1.0 and "holding height" in failsafe[0]["data"]["message"]


def test_a_client_that_stays_behind_is_dropped_with_a_reason_and_others_keep_everything(monkeypatch):
    clock = [100.0]  # the hub's clock (time.monotonic there): 20 ms per message, as from the 50 Hz loop
    monkeypatch.setattr(hub_module, "time", SimpleNamespace(monotonic=lambda: clock[0]))

    async def scenario():
        hub = Hub(maxlen=8, lag_limit_s=0.2)
        stuck, healthy = hub.subscribe(), hub.subscribe()
        received: list[str] = []
        arrived: asyncio.Queue[str] = asyncio.Queue()

        async def never_returns(_text: str) -> None:
            await asyncio.Event().wait()  # a client that does not read: its send never completes

        async def keeps_up(text: str) -> None:
            received.append(text)
            arrived.put_nowait(text)

        stuck.sender = asyncio.create_task(stuck.pump(never_returns))
        healthy.sender = asyncio.create_task(healthy.pump(keeps_up))
        started = time.monotonic()
        for i in range(40):  # 50 Hz for 0.8 s of the hub's clock
            hub.publish(str(i))
            clock[0] += 0.02
            try:  # the healthy client has it before the next one is published
                assert await asyncio.wait_for(arrived.get(), 5) == str(i)
            except TimeoutError:
                raise AssertionError(f"the healthy client did not get message {i} within 5 s") from None
        done, _ = await asyncio.wait([stuck.sender], timeout=5)
        assert done, "the stuck client's sender was not cancelled within 5 s"
        elapsed = time.monotonic() - started
        hub.unsubscribe(stuck)  # its connection closes: what it dropped stays counted
        hub.unsubscribe(stuck)
        assert hub.counters() | {"published": 0} == {"clients": 1, "published": 0, "kicked": 1,
                                                     "dropped": stuck.dropped}
        return stuck, healthy, received, elapsed

    stuck, healthy, received, elapsed = asyncio.run(scenario())
    assert elapsed < 1.5  # publishing never waited for the stuck client
    assert stuck.kick_reason is not None and "too slow" in stuck.kick_reason and stuck.sender.cancelled()
    assert stuck.dropped > 0 and len(stuck.queue) == 8  # the newest 8 kept, the oldest dropped
    assert received == [str(i) for i in range(40)] and healthy.dropped == 0 and healthy.kick_reason is None
    assert CLOSE_TOO_SLOW == 4008


@pytest.mark.slow
def test_a_real_client_that_does_not_read_is_closed_with_code_4008(tmp_path):
    import socket

    from .conftest import LiveServer

    with LiveServer(tmp_path, ws_queue_len=16, ws_lag_limit_s=0.5) as live, live.client() as api:
        api.post("/api/session", json={"source": "sim"})
        sock = socket.socket()
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)  # a small window fills up sooner
        sock.connect(("127.0.0.1", live.port))
        with connect(f"{live.ws_url}/ws/telemetry", sock=sock, ping_interval=None) as slow:  # it does not read
            slow.recv(timeout=5)
            api.put("/api/session/sim", json={"time_warp": 20})
            kicked = wait_until(lambda: api.get("/api/session").json()["ws"]["kicked"], 90,
                                "the client that does not read to be kicked", interval_s=0.2)
            assert kicked == 1
            with pytest.raises(ConnectionClosed) as closed:
                while True:  # the backlog, then the close frame
                    slow.recv(timeout=10)
        assert closed.value.rcvd is not None and closed.value.rcvd.code == CLOSE_TOO_SLOW
        assert "too slow" in closed.value.rcvd.reason
        api.delete("/api/session")


def test_a_fault_in_the_source_ends_the_flight_as_interrupted_with_an_error_event(tmp_path):
    from server.sources import SOURCES
    from server.sources.base import SourceSpec
    from server.sources.sim import SimSource

    class Faulty(SimSource):
        def produce(self, steps):
            if self.t > 0.5:
                raise FloatingPointError("plant diverged")
            return super().produce(steps)

    from .conftest import LiveServer

    spec = SourceSpec("sim", SOURCES["sim"].request, Faulty, SOURCES["sim"].config)
    with LiveServer(tmp_path, sources={"sim": spec}) as live, live.client() as api:
        flight_id = api.post("/api/session", json={"source": "sim"}).json()["flight_id"]
        flight = wait_until(lambda: (f := api.get(f"/api/flights/{flight_id}").json())["status"] != "active" and f,
                            10, "the faulty flight to end")
        assert flight["status"] == "interrupted"
        assert flight["events"][-1]["kind"] == "error"
        assert "plant diverged" in flight["events"][-1]["data"]["message"]
        assert api.get("/api/session").json()["active"] is False
