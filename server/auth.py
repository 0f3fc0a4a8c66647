"""Tokens and roles: the configured token (AIRSHIP_GS_TOKEN, or generated once and kept, mode 0600,
in the data folder) is the admin's; named tokens with a role live hashed in the database
(server/tokens.py). `authenticate` is the routers' dependency (see server/app.py)."""

from __future__ import annotations

import hmac
import os
import secrets
from pathlib import Path

from fastapi import Depends, HTTPException, Request, WebSocket

from server.tokens import Identity, identify

TOKEN_FILE = "operator-token"
MUTATING_METHODS = frozenset({"POST", "PUT", "PATCH", "DELETE"})


def load_or_create_token(data_dir: Path, configured: str | None) -> tuple[str, bool]:
    """Return (token, created): the configured one, the stored one, or a new one written with mode 0600."""
    if configured:
        return configured, False
    path = data_dir / TOKEN_FILE
    if path.exists() and (stored := path.read_text().strip()):
        return stored, False
    data_dir.mkdir(parents=True, exist_ok=True)
    token = secrets.token_urlsafe(24)
    temporary = path.with_name(f".{TOKEN_FILE}.{os.getpid()}")  # whole or absent, never empty
    fd = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(token + "\n")
    os.replace(temporary, path)
    return token, True


def token_matches(expected: str, given: str | None) -> bool:
    """A non-empty token equal to the expected one (compared in constant time)."""
    return bool(expected and given) and hmac.compare_digest(expected.encode(), given.encode())


def bearer_token(conn: Request | WebSocket) -> str | None:
    """The token of `Authorization: Bearer TOKEN`, or None."""
    scheme, _, token = conn.headers.get("authorization", "").partition(" ")
    return token.strip() or None if scheme.lower() == "bearer" else None


def identity_of(conn: Request | WebSocket, token: str | None) -> Identity | None:
    """Whose token this is (the configured admin token, or a stored one), or None."""
    if not token:
        return None
    with conn.app.state.sessionmaker() as db:
        return identify(db, conn.app.state.token, token)


def _refuse(status: int, detail: str) -> HTTPException:
    return HTTPException(status, detail, headers={"WWW-Authenticate": "Bearer"} if status == 401 else None)


def authenticate(request: Request) -> Identity | None:
    """The routers' dependency (given to `include_router`, so it runs before any of a route's own,
    and before any state is read): a mutating request needs a valid `Authorization: Bearer TOKEN`
    (401) of the operator role or above (403). Reads are open (None without a token)."""
    token = bearer_token(request)
    if request.method not in MUTATING_METHODS:
        return identity_of(request, token) if token else None
    identity = identity_of(request, token)
    if identity is None:
        raise _refuse(401, "operator token required: Authorization: Bearer TOKEN")
    if not identity.may("operator"):
        raise _refuse(403, f"{identity.name} has the {identity.role} role: this needs the operator role")
    return identity


def require_admin(identity: Identity | None = Depends(authenticate)) -> Identity:
    """A route's extra dependency: the admin role (403 otherwise)."""
    if identity is None:
        raise _refuse(401, "admin token required: Authorization: Bearer TOKEN")
    if not identity.may("admin"):
        raise _refuse(403, f"{identity.name} has the {identity.role} role: this needs the admin role")
    return identity


def require_operator(identity: Identity | None = Depends(authenticate)) -> str:
    """Who is acting, for the event log: the token's name (authenticate, run once per request)."""
    return identity.name if identity is not None else "anonymous"


def websocket_token(ws: WebSocket) -> str | None:
    """The token a WebSocket client offered: `Authorization: Bearer` header or `?token=` (browsers)."""
    return bearer_token(ws) or ws.query_params.get("token")
