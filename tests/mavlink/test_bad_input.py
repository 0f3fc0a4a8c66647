"""Bad input to the MAVLink edges: a clear error naming what is wrong, and nothing changed."""

from __future__ import annotations

import pytest

from cli.main import main

from .conftest import LiveServer, free_udp_port


@pytest.mark.parametrize("args, message", [
    (("sitl", "--sysid", "0"), "--sysid must be 1-250"),
    (("sitl", "--wind", "-2", "0"), "--wind speed must be >= 0"),
    (("sitl", "--origin", "91,0,0"), "latitude/longitude out of range"),
    (("sitl", "--mavlink", "tcp:127.0.0.1:1"), "tcp:127.0.0.1:1"),
    (("serve", "--source", "mavlink:bogus"), "source: "),
    (("serve", "--source", "mavlink"), "expected sim or mavlink:URL"),
])
def test_cli_refuses_with_one_line_and_status_2(args, message, capsys):
    try:
        status = main(list(args))
    except SystemExit as exc:
        status = exc.code
    assert status == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0]


def test_session_requests_name_the_bad_field(tmp_path):
    with LiveServer(tmp_path) as server, server.client() as api:
        for body, field in (({"source": "mavlink"}, "url"),
                            ({"source": "mavlink", "url": "http://example"}, "url"),
                            ({"source": "mavlink", "url": "udpin:127.0.0.1:99999"}, "url"),
                            ({"source": "mavlink", "url": "udpin:127.0.0.1:14550", "baud": -1}, "baud"),
                            ({"source": "mavlink", "url": "udpin:127.0.0.1:14550", "bogus": 1}, "bogus")):
            r = api.post("/api/session", json=body)
            assert r.status_code == 422, body
            assert field in r.text
        assert api.get("/api/session").json()["active"] is False
        r = api.post("/api/session", json={"source": "mavlink", "url": f"udpin:127.0.0.1:{free_udp_port()}"})
        assert r.status_code == 201, r.text  # no vehicle yet: the session waits for one
        for path, body in (("/api/session/gains", {"height": {"P": 99}}), ("/api/session/gains", {"hlc": {"a_per_m": -1}}),
                           ("/api/session/mode", {"mode": "warp"})):
            r = api.put(path, json=body)
            assert r.status_code == 422, (path, body, r.text)
        assert api.put("/api/session/sim", json={"paused": True}).status_code == 409
        assert api.post("/api/session/iterms", json={"height": 1.0}).status_code == 409
        r = api.put("/api/session/mode", json={"mode": "idle"})
        assert r.status_code == 409 and "no HEARTBEAT" in r.text  # nobody to command
        assert api.delete("/api/session").status_code == 200
