"""Tokens with roles against a real server: every mutating route with no token, a viewer's, an
operator's and an admin's; the event log names the token; the CLI makes, lists and revokes tokens."""

from __future__ import annotations

import json
import re
import sqlite3

import pytest
import sqlalchemy as sa
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from cli.main import main
from server.db.models import AccessToken
from server.tokens import create_token, hash_token
from tests.waiting import wait_until

from .conftest import TOKEN
from .test_auth_routes import MUTATING

ADMIN_ONLY = {("DELETE", "/api/flights/{flight_id}")}


@pytest.fixture(scope="module")
def tokens(server) -> dict[str | None, str | None]:
    with server.app.state.sessionmaker() as db:
        made = {role: create_token(db, f"{role}-1", role) for role in ("viewer", "operator")}
    return {None: None, **made, "admin": TOKEN}


def _expected(role: str | None, method: str, path: str) -> int | None:
    """401 or 403 where the role may not; None where the check lets the request through."""
    if role is None:
        return 401
    if role == "viewer" or (role == "operator" and (method, path) in ADMIN_ONLY):
        return 403
    return None


@pytest.mark.parametrize("role", [None, "viewer", "operator", "admin"], ids=str)
@pytest.mark.parametrize(("method", "path"), MUTATING, ids=[f"{m} {p}" for m, p in MUTATING])
def test_each_mutating_route_against_each_role(server, tokens, role, method, path):
    url = re.sub(r"\{[^}]+\}", "999999", path)  # no such flight or mission: nothing is destroyed
    with server.client(token=tokens[role]) as client:
        r = client.request(method, url, json={})
        if r.status_code == 201 and path == "/api/session":
            client.delete("/api/session")
    expected = _expected(role, method, path)
    if expected is None:
        assert r.status_code not in (401, 403), (role, method, path, r.text)
    else:
        assert r.status_code == expected, (role, method, path, r.status_code, r.text)
        assert ("token" if expected == 401 else "role") in r.json()["detail"]


@pytest.mark.backends("sqlite", "postgresql")
def test_tokens_are_stored_hashed(server, tokens):
    with server.app.state.sessionmaker() as db:
        rows = {row.name: row for row in db.scalars(sa.select(AccessToken))}
    assert rows["operator-1"].role == "operator" and rows["viewer-1"].role == "viewer"
    assert rows["operator-1"].token_hash == hash_token(tokens["operator"]) != tokens["operator"]
    assert all(tokens["operator"] not in (row.token_hash, row.name) for row in rows.values())


@pytest.mark.backends("sqlite", "postgresql")
def test_the_event_log_names_the_token_and_a_viewer_changes_nothing(server, tokens):
    with server.client(token=tokens["operator"]) as op, server.client(token=tokens["viewer"]) as viewer:
        r = op.post("/api/session", json={"source": "sim"})
        assert r.status_code == 201, r.text
        try:
            assert viewer.put("/api/session/mode", json={"mode": "closed_loop"}).status_code == 403
            assert op.put("/api/session/mode", json={"mode": "closed_loop"},
                          headers={"X-Operator": "mallory"}).status_code == 200
            flight_id = r.json()["flight_id"]
            events = wait_until(lambda: [e for e in op.get(f"/api/flights/{flight_id}").json()["events"]
                                         if e["kind"] == "mode"], 10, "the mode event")
        finally:
            assert op.delete("/api/session").status_code == 200
        with server.client(token=TOKEN) as admin:
            start = [e for e in admin.get(f"/api/flights/{flight_id}").json()["events"] if e["kind"] == "session_start"]
            assert op.delete(f"/api/flights/{flight_id}").status_code == 403
            assert admin.delete(f"/api/flights/{flight_id}").status_code == 204
    assert [e["operator"] for e in events] == ["operator-1"] and start[0]["operator"] == "operator-1"


def test_control_socket_needs_the_operator_role(server, tokens):
    with connect(f"{server.ws_url}/ws/control?token={tokens['viewer']}") as ws, \
            pytest.raises(ConnectionClosed) as closed:
        ws.recv(timeout=5)
    assert closed.value.rcvd.code == 4403 and "operator role" in closed.value.rcvd.reason
    for role, name in (("operator", "operator-1"), ("admin", "admin")):
        headers = {"Authorization": f"Bearer {tokens[role]}"}
        with connect(f"{server.ws_url}/ws/control", additional_headers=headers) as ws:
            hello = json.loads(ws.recv(timeout=5))
        assert hello["type"] == "hello" and (hello["role"], hello["name"]) == (role, name)


def test_cli_creates_lists_and_revokes_tokens(tmp_path, capsys):
    db = f"sqlite:///{tmp_path / 'gs.sqlite3'}"
    assert main(["token", "create", "--role", "operator", "--name", "alice", "--db", db]) == 0
    token = capsys.readouterr().out.strip()
    assert len(token) >= 40
    assert main(["token", "list", "--db", db]) == 0
    listing = capsys.readouterr().out
    assert "alice\toperator\t" in listing and token not in listing
    with sqlite3.connect(tmp_path / "gs.sqlite3") as conn:
        assert conn.execute("SELECT token_hash FROM tokens").fetchall() == [(hash_token(token),)]
    assert main(["token", "create", "--role", "viewer", "--name", "alice", "--db", db]) == 2
    assert "already has a token" in capsys.readouterr().err
    assert main(["token", "revoke", "alice", "--db", db]) == 0
    capsys.readouterr()
    assert main(["token", "revoke", "alice", "--db", db]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no token named 'alice'" in err


@pytest.mark.parametrize("argv", [
    ["token", "create", "--role", "pilot", "--name", "bob"],
    ["token", "create", "--role", "viewer", "--name", "no spaces"],
    ["token", "create", "--role", "viewer", "--name", "admin"],
    ["token", "create", "--role", "viewer"],
    ["token", "list", "--db", ""],
], ids=["bad-role", "bad-name", "reserved-name", "no-name", "empty-db"])
def test_cli_bad_input_is_one_line_and_exit_2(tmp_path, capsys, argv):
    with pytest.raises(SystemExit) as exited:
        code = main([*argv, *([] if "--db" in argv else ["--db", f"sqlite:///{tmp_path / 'gs.sqlite3'}"])])
        raise SystemExit(code)
    assert exited.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error" in err


def test_a_revoked_token_stops_working(server):
    from server.tokens import revoke_token

    with server.app.state.sessionmaker() as db:
        token = create_token(db, "short-lived", "operator")
    with server.client(token=token) as client:
        assert client.put("/api/session/mode", json={"mode": "idle"}).status_code == 409  # past the check
        with server.app.state.sessionmaker() as db:
            revoke_token(db, "short-lived")
        assert client.put("/api/session/mode", json={"mode": "idle"}).status_code == 401
