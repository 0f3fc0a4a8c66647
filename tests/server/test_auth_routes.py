"""Authentication before anything: every mutating route of the app refuses a missing or wrong token with 401.

The table is the app's own routes, so a new mutating route without the check fails here."""

from __future__ import annotations

import re
import tempfile
from pathlib import Path

import pytest
from fastapi.routing import APIRoute, APIWebSocketRoute
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from server.app import create_app
from server.auth import MUTATING_METHODS
from server.settings import Settings

from .conftest import TOKEN


def _routes(routes) -> list:
    """`app.routes` flattened: an included router (FastAPI keeps it as one entry) gives its own routes."""
    flat = []
    for route in routes:
        inner = getattr(route, "original_router", None)
        flat.extend(_routes(inner.routes) if inner is not None else [route])
    return flat


with tempfile.TemporaryDirectory() as _folder:  # only the routes are read; nothing starts
    APP_ROUTES = _routes(create_app(Settings(data_dir=Path(_folder), token=TOKEN)).routes)


def _mutating_routes() -> list[tuple[str, str]]:
    return sorted((method, route.path) for route in APP_ROUTES if isinstance(route, APIRoute)
                  for method in route.methods & MUTATING_METHODS)


MUTATING = _mutating_routes()
CONTROL_SOCKETS = ["/ws/control"]


def test_the_table_covers_the_routes_that_change_state():
    assert ("PUT", "/api/session/mode") in MUTATING and ("DELETE", "/api/flights/{flight_id}") in MUTATING
    assert len(MUTATING) >= 15
    sockets = {r.path for r in APP_ROUTES if isinstance(r, APIWebSocketRoute)}
    assert set(CONTROL_SOCKETS) <= sockets


@pytest.mark.parametrize("token", [None, "wrong-token"], ids=["no-token", "wrong-token"])
@pytest.mark.parametrize(("method", "path"), MUTATING, ids=[f"{m} {p}" for m, p in MUTATING])
def test_a_mutating_route_refuses_a_missing_or_wrong_token_before_reading_state(server, method, path, token):
    assert server.app.state.runtime.current() is None  # so a state check would answer 409, not 401
    url = re.sub(r"\{[^}]+\}", "1", path)
    with server.client(token=token) as client:
        r = client.request(method, url, json={})
    assert r.status_code == 401, (method, path, r.status_code, r.text)
    assert "token" in r.json()["detail"] and r.headers["www-authenticate"] == "Bearer"


@pytest.mark.parametrize("path", CONTROL_SOCKETS)
@pytest.mark.parametrize("token", [None, "wrong-token"], ids=["no-token", "wrong-token"])
def test_a_control_socket_refuses_a_missing_or_wrong_token(server, path, token):
    query = f"?token={token}" if token else ""
    with connect(f"{server.ws_url}{path}{query}") as ws, pytest.raises(ConnectionClosed) as closed:
        ws.recv(timeout=5)
    assert closed.value.rcvd.code == 4401 and "token" in closed.value.rcvd.reason  # 4401: the socket's 401


def test_read_routes_stay_open_and_a_valid_token_gets_past_the_check(server):
    with server.client(token=None) as anon, server.client() as authed:
        assert anon.get("/api/session").json() == {"active": False}
        r = authed.put("/api/session/mode", json={"mode": "idle"})
    assert r.status_code == 409 and "no active session" in r.json()["detail"]
