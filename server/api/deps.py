"""FastAPI dependencies shared by the routers: the database session and the runtime."""

from __future__ import annotations

from collections.abc import Iterator

from fastapi import HTTPException, Request
from sqlalchemy.orm import Session as DBSession

from server.runtime.manager import Runtime
from server.runtime.session import Session


def db(request: Request) -> Iterator[DBSession]:
    with request.app.state.sessionmaker() as session:
        yield session


def runtime(request: Request) -> Runtime:
    return request.app.state.runtime


def active_session(request: Request) -> Session:
    """The running vehicle session, or 409."""
    session = request.app.state.runtime.current()
    if session is None:
        raise HTTPException(409, "no active session: start one with POST /api/session")
    return session
