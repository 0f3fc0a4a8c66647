"""WebSocket endpoints: /ws/telemetry (every sample and event) and /ws/control (joystick setpoints).

Messages are JSON objects with a `type`:
- `hello` (first, on both): the flight-log columns and whether a session is running; on control
  also the token's `name` and `role`;
- `sample`: the flight-log fields of one tick plus `flight_id`, `seq` (1, 2, ... per flight) and
  `t_wall` (Unix time the server produced it);
- `event`: `kind` (mode, gains, failsafe, session_start, ...), `t_s`, `operator`, `data`;
- `error` (control only): why a message was not applied.
A telemetry client that keeps falling behind is closed with code 4008 and a reason.
"""

from __future__ import annotations

import asyncio
import contextlib
import json

from fastapi import APIRouter, WebSocket, WebSocketDisconnect
from pydantic import ValidationError

from server.api.schemas import Setpoints
from server.auth import identity_of, websocket_token
from server.runtime.hub import CLOSE_TOO_SLOW
from server.sources.base import error_line, one_line
from telemetry.columns import COLUMNS

router = APIRouter()
CLOSE_UNAUTHORIZED = 4401
CLOSE_FORBIDDEN = 4403  # a valid token without the operator role
CLOSE_TIMEOUT_S = 5.0  # a kicked client gets this long to take the close frame after its backlog


def _hello(ws: WebSocket, **extra: str) -> str:
    session = ws.app.state.runtime.current()
    return json.dumps({"type": "hello", "columns": COLUMNS,
                       "flight_id": None if session is None else session.flight_id, **extra})


async def _drain_client(ws: WebSocket) -> None:
    """Read (and ignore) what a telemetry client sends, until it goes away."""
    with contextlib.suppress(WebSocketDisconnect):
        while (await ws.receive())["type"] != "websocket.disconnect":
            pass


@router.websocket("/ws/telemetry")
async def telemetry(ws: WebSocket) -> None:
    await ws.accept()
    await ws.send_text(_hello(ws))
    hub = ws.app.state.hub
    sub = hub.subscribe()
    sub.sender = asyncio.create_task(sub.pump(ws.send_text))
    reader = asyncio.create_task(_drain_client(ws))
    try:
        await asyncio.wait({sub.sender, reader}, return_when=asyncio.FIRST_COMPLETED)
    finally:
        hub.unsubscribe(sub)
        for task in (sub.sender, reader):
            task.cancel()
        if sub.kick_reason is not None:
            with contextlib.suppress(Exception):
                await asyncio.wait_for(ws.close(CLOSE_TOO_SLOW, sub.kick_reason[:120]), CLOSE_TIMEOUT_S)


@router.websocket("/ws/control")
async def control(ws: WebSocket) -> None:
    await ws.accept()
    identity = identity_of(ws, websocket_token(ws))
    if identity is None:
        await ws.close(CLOSE_UNAUTHORIZED, "operator token required (Authorization: Bearer or ?token=)")
        return
    if not identity.may("operator"):
        await ws.close(CLOSE_FORBIDDEN, f"{identity.name} has the {identity.role} role: control needs the operator role")
        return
    operator = identity.name
    await ws.send_text(_hello(ws, name=identity.name, role=identity.role))  # the GUI shows the role
    with contextlib.suppress(WebSocketDisconnect):
        while (message := await ws.receive())["type"] != "websocket.disconnect":
            text = message.get("text")
            error = ("a binary frame: send setpoints as JSON text" if text is None
                     else await _apply_setpoints(ws, text, operator))
            if error:
                await ws.send_text(json.dumps({"type": "error", "detail": error}))


async def _apply_setpoints(ws: WebSocket, text: str, operator: str) -> str | None:
    """Apply one joystick message (streamed setpoints, so the failsafe watches them); the error or None."""
    try:
        values = Setpoints.model_validate_json(text).given()
    except ValidationError as exc:
        return one_line(exc)
    session = ws.app.state.runtime.current()
    if session is None:
        return "no active session"
    try:
        await session.command(lambda: session.source.set_setpoints(values, streamed=True), operator)
    except ValueError as exc:  # SourceError too
        return error_line(exc)
    return None
