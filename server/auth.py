"""The operator token: from AIRSHIP_GS_TOKEN, or generated once and kept (mode 0600) in the data folder."""

from __future__ import annotations

import hmac
import os
import secrets
from pathlib import Path

from fastapi import HTTPException, Request, WebSocket
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

TOKEN_FILE = "operator-token"
_bearer = HTTPBearer(auto_error=False, description="operator token (printed by `airship-gs serve`)")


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


def operator_name(request: Request | WebSocket) -> str:
    """Who did it, for the event log: the optional X-Operator header (default "operator")."""
    return (request.headers.get("x-operator") or "operator").strip()[:64] or "operator"


MUTATING_METHODS = frozenset({"POST", "PUT", "PATCH", "DELETE"})


async def require_operator(request: Request) -> str:
    """The routers' dependency (given to `include_router`, so it runs before any of a route's own): a mutating
    request needs a valid `Authorization: Bearer TOKEN` (401 otherwise); returns who is acting.

    Handlers that name the operator depend on it too; FastAPI caches it per request, so it runs once."""
    if request.method not in MUTATING_METHODS:
        return operator_name(request)
    creds: HTTPAuthorizationCredentials | None = await _bearer(request)
    if creds is None or not token_matches(request.app.state.token, creds.credentials):
        raise HTTPException(401, "operator token required: Authorization: Bearer TOKEN",
                            headers={"WWW-Authenticate": "Bearer"})
    return operator_name(request)


def websocket_token(ws: WebSocket) -> str | None:
    """The token a WebSocket client offered: `Authorization: Bearer` header or `?token=` (browsers)."""
    header = ws.headers.get("authorization", "")
    if header.lower().startswith("bearer "):
        return header[7:].strip()
    return ws.query_params.get("token")
