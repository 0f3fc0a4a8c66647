"""GET /api/health: is the server up, its database reachable, a session running."""

from __future__ import annotations

from importlib.metadata import version
from typing import Annotated, Any

import sqlalchemy as sa
from fastapi import APIRouter, Depends, Request
from sqlalchemy.orm import Session as DBSession

from server.api import deps

router = APIRouter(tags=["health"])


@router.get("/api/health", summary="Liveness and database check")
def health(request: Request, db: Annotated[DBSession, Depends(deps.db)]) -> dict[str, Any]:
    db.execute(sa.text("SELECT 1"))
    session = request.app.state.runtime.current()
    return {"status": "ok", "version": version("airship-gs"), "database": db.get_bind().dialect.name,
            "session_active": session is not None, "warmed_up": request.app.state.runtime.warmed_up()}
