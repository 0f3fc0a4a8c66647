"""The FastAPI application: `create_app(settings)` wires database, runtime, REST, WebSocket and the GUI."""

from __future__ import annotations

import sys
from contextlib import asynccontextmanager

from fastapi import Depends, FastAPI
from fastapi.exceptions import RequestValidationError
from fastapi.middleware.cors import CORSMiddleware
from fastapi.staticfiles import StaticFiles

from server.api import calibrate, flights, health, imports, missions, session, tlog, ws
from server.api.errors import validation_error
from server.api.limits import BodySizeLimit
from server.auth import authenticate, load_or_create_token
from server.db.engine import make_engine, make_sessionmaker
from server.db.migrate import mark_interrupted, upgrade
from server.db.writer import SampleWriter
from server.runtime.calibrations import Calibrations
from server.runtime.hub import Hub
from server.runtime.manager import Runtime
from server.settings import Settings
from server.sources import configured_sources
from server.sources.base import SourceSpec
from server.sources.mavlink import live_request

SWITCH_INTERVAL_S = 0.001  # GIL hand-over: a busy request thread delays the 50 Hz tick by at most this


def create_app(settings: Settings | None = None, *, sources: dict[str, SourceSpec] | None = None,
               port: int | None = None) -> FastAPI:
    """The app for `settings`; `port` is the one actually bound (for the CORS origin) when it differs."""
    settings = settings or Settings()
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    token, token_created = load_or_create_token(
        settings.data_dir, settings.token.get_secret_value() if settings.token else None)

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        sys.setswitchinterval(SWITCH_INTERVAL_S)
        engine = make_engine(settings.database_url())
        upgrade(engine)
        app.state.interrupted = mark_interrupted(engine)
        app.state.engine = engine
        app.state.sessionmaker = make_sessionmaker(engine)
        app.state.hub = Hub(settings.ws_queue_len, settings.ws_lag_limit_s)
        writer = SampleWriter(engine)
        app.state.runtime = Runtime(app.state.sessionmaker, writer, app.state.hub,
                                    configured_sources(settings) if sources is None else sources,
                                    commit_interval_s=settings.commit_interval_s,
                                    max_sessions=settings.max_sessions)
        app.state.runtime.warm_up()
        if settings.source.startswith("mavlink:"):  # serve --source mavlink:URL connects at start
            await app.state.runtime.start(live_request(settings.source, settings.guidance), None)
        try:
            yield
        finally:
            await app.state.runtime.shutdown()
            app.state.calibrations.close()
            writer.close()
            engine.dispose()

    app = FastAPI(title="airship-gs", summary="Ground station for the Mk-II ALTAV finless airship",
                  version="0.1.0", lifespan=lifespan)
    app.state.settings = settings
    app.state.token = token
    app.state.token_created = token_created
    app.state.calibrations = Calibrations()
    app.add_middleware(CORSMiddleware, allow_origins=[settings.own_origin(port), *settings.cors_origins],
                       allow_methods=["*"], allow_headers=["*"])
    app.add_middleware(BodySizeLimit, max_bytes=settings.max_upload_bytes)
    app.add_exception_handler(RequestValidationError, validation_error)
    for module in (health, session, missions, imports, flights, calibrate, tlog):
        # the token is checked here, before any route's own dependencies read state
        app.include_router(module.router, dependencies=[Depends(authenticate)])
    app.include_router(ws.router)  # /ws/control checks its token first thing (close 4401, 4403)
    if settings.web_dir.is_dir():
        app.mount("/", StaticFiles(directory=settings.web_dir, html=True), name="web")
    return app
