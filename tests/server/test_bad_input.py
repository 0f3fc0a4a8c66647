"""Bad input gets a clear 4xx naming what is wrong, and changes nothing."""

from __future__ import annotations

import select
import socket

import pytest


def _detail(r) -> str:
    body = r.json()["detail"]
    if isinstance(body, list):  # FastAPI's validation errors: [{"loc": [...], "msg": ...}]
        return "; ".join(".".join(map(str, e["loc"])) + ": " + e["msg"] for e in body)
    return body


@pytest.mark.parametrize("body, named", [
    ('{"mode": "closed_loop"', "JSON decode error"),  # malformed JSON (position named)
    ('{"mode": 3}', "mode"),  # wrong type
    ('{"mode": "hover"}', "mode"),  # unknown mode
    ('{"mode": "manual", "thrust_n": [1, 1, 1], "servo_deg": [0, 0, 0, 0]}', "thrust_n"),
    ('{"mode": "manual", "thrust_n": [1, 1, 1, NaN], "servo_deg": [0, 0, 0, 0]}', "thrust_n.3"),
    ('{"mode": "frozen", "average_s": Infinity}', "average_s"),
    ('{"mode": "idle", "colour": "red"}', "colour"),
    ('[]', "body"),
    ('{"mode": "manual", "thrust_n": [1, 1, 1, 1], "servo_deg": [1e6, 0, 0, 0]}', "servo_deg.0"),
])
def test_bad_mode_requests(api, sim, body, named):
    before = api.get("/api/session").json()["samples"]
    r = api.put("/api/session/mode", content=body, headers={"Content-Type": "application/json"})
    assert r.status_code == 422, r.text
    assert named in _detail(r)
    assert "mode" not in [e["kind"] for e in api.get(f"/api/flights/{sim['flight_id']}").json()["events"]]
    assert api.get("/api/session").json()["samples"] >= before  # still flying, in idle


@pytest.mark.parametrize("body, named", [
    ('{"height_m": "high"}', "height_m"),
    ('{"height_m": NaN}', "height_m"),
    ('{"yaw_deg": -Infinity}', "yaw_deg"),
    ('{"roll_deg": 80}', "roll_deg"),
    ('{}', "at least one"),
    ('{"altitude": 3}', "altitude"),
    ('{"height_m": "3"}', "height_m"),  # no coercion: a string is not a number
    ('{"height_m": true}', "height_m"),
])
def test_bad_setpoints(api, sim, body, named):
    api.put("/api/session/mode", json={"mode": "closed_loop", "setpoints": {"height_m": 1}})
    r = api.put("/api/session/setpoints", content=body, headers={"Content-Type": "application/json"})
    assert r.status_code == 422 and named in _detail(r), r.text


@pytest.mark.parametrize("body, named", [
    ({"height": {"P": 99}}, "height.P"),
    ({"height": {"P": -1}}, "height.P"),
    ({"height": {"Q": 1}}, "height.Q"),
    ({"tail": {"P": 1}}, "tail"),
    ({"filters": {"height_hz": 1000}}, "filters.height_hz"),
    ({"hlc": {"chi_max_deg": 500}}, "hlc.chi_max_deg"),
    ({"hlc": {"law": "teleport"}}, "hlc.law"),
    ({"height": {"P": True}}, "height.P"),
    ({"hlc": {"kp_chi": "3"}}, "hlc.kp_chi"),
])
def test_gains_out_of_range_change_nothing(api, sim, body, named):
    before = api.get("/api/session/gains").json()["gains"]
    r = api.put("/api/session/gains", json={"roll": {"P": 0.03}, **body})  # a good value beside the bad one
    assert r.status_code == 422 and named in _detail(r), r.text
    assert api.get("/api/session/gains").json()["gains"] == before


def test_nan_in_gains_json_is_refused(api, sim):
    r = api.put("/api/session/gains", content='{"height": {"P": NaN}}', headers={"Content-Type": "application/json"})
    assert r.status_code == 422 and "height.P" in _detail(r)


def test_bad_session_start_names_the_field_and_starts_nothing(api):
    assert api.get("/api/session").json()["active"] is False
    for body, named in (({"source": "sim", "preset": "mk9"}, "preset"),
                        ({"source": "sim", "params": {"k_omegaa": 1.0}}, "k_omegaa"),
                        ({"source": "sim", "initial": {"altitude": 3}}, "altitude"),
                        ({"source": "sim", "wind": {"speed_mps": -1}}, "wind.speed_mps"),
                        ({"source": "warp-drive"}, "source"),
                        ({"source": "sim", "gain_preset": "best"}, "preset"),
                        ({"source": "sim", "params": {"k_omega": 1e9}}, "k_omega"),
                        ({"source": "sim", "initial": {"thrust1_n": 1e6}}, "thrust1_n"),
                        ({"source": "sim", "initial": {"height_m": -10}}, "height_m"),
                        ({"source": "sim", "initial": {"servo1_deg": 500}}, "servo1_deg"),
                        ({"source": "sim", "seed": "1"}, "seed"),
                        ({"source": "sim", "mission_id": 1.0}, "mission_id")):
        r = api.post("/api/session", json=body)
        assert r.status_code == 422 and named in _detail(r), (body, r.text)
    assert api.get("/api/session").json()["active"] is False
    assert api.get("/api/flights", params={"status": "active"}).json() == []


def test_commands_without_a_session_are_409(api):
    assert api.get("/api/session").json()["active"] is False
    assert api.put("/api/session/mode", json={"mode": "idle"}).status_code == 409
    assert api.get("/api/session/gains").status_code == 409


def test_bad_csv_selection_and_unknown_flight(api):
    assert api.get("/api/flights/424242").status_code == 404
    flights = api.get("/api/flights").json()
    if flights:
        r = api.get(f"/api/flights/{flights[0]['id']}/log.csv", params={"columns": "t_s,altitude"})
        assert r.status_code == 422 and "altitude" in _detail(r)
        r = api.get(f"/api/flights/{flights[0]['id']}/log.csv", params={"t_from": 5, "t_to": 1})
        assert r.status_code == 422 and "t_from" in _detail(r)
    assert api.get("/api/flights", params={"status": "lost"}).status_code == 422


def _raw_request(port: int, head: bytes, body_chunks, timeout: float = 10.0) -> tuple[bytes, int]:
    """Send a request by hand, stopping as soon as the server answers; return the answer's head and
    how many body bytes went out."""
    sent = 0
    with socket.create_connection(("127.0.0.1", port), timeout=timeout) as sock:
        sock.sendall(head)
        sock.settimeout(2.0)
        for chunk in body_chunks:
            if select.select([sock], [], [], 0)[0]:
                break  # the server has answered
            try:
                sock.sendall(chunk)
            except (TimeoutError, BrokenPipeError, ConnectionResetError):
                break  # it stopped reading
            sent += len(chunk)
        sock.settimeout(timeout)
        response = b""
        while b"\r\n\r\n" not in response:
            part = sock.recv(65536)
            if not part:
                break
            response += part
    return response, sent


def test_a_50_mb_upload_is_refused_with_413_before_it_is_read(server):
    size = 50 * 1024 * 1024
    head = (f"POST /api/missions HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer test-operator-token\r\n"
            f"Content-Type: application/json\r\nContent-Length: {size}\r\n\r\n").encode()
    response, sent = _raw_request(server.port, head, (b"x" * 65536 for _ in range(size // 65536)))
    assert response.startswith(b"HTTP/1.1 413"), response[:200]
    assert b"over the limit" in response or b"413" in response
    assert sent < size / 4  # answered long before the client could send it all


def test_a_chunked_upload_without_length_is_cut_off_at_the_limit(server):
    head = (b"POST /api/missions HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer test-operator-token\r\n"
            b"Content-Type: application/json\r\nTransfer-Encoding: chunked\r\n\r\n")
    chunk = b"10000\r\n" + b"x" * 0x10000 + b"\r\n"
    response, sent = _raw_request(server.port, head, (chunk for _ in range(800)))  # 50 MB offered
    assert response.startswith(b"HTTP/1.1 413"), response[:200]
    assert sent < 25 * 1024 * 1024


def test_wrong_types_are_not_coerced(api, sim):
    assert api.post("/api/session/iterms", json={"height": True}).status_code == 422
    r = api.put("/api/session/sim", json={"paused": "yes"})
    assert r.status_code == 422 and "paused" in _detail(r)
    assert api.get("/api/session").json()["paused"] is False
    assert api.post("/api/session/mission", json={"mission_id": "1"}).status_code == 422
