"""`airship-gs serve`: the ground-station server (REST, WebSocket, GUI) on uvicorn."""

from __future__ import annotations

import argparse
import socket
import sys

from pydantic import ValidationError

from server.settings import Settings
from server.sources.base import one_line


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("serve", help="run the ground-station server",
                       description="Run the ground station; flags override AIRSHIP_GS_* environment variables.")
    p.add_argument("--host", help="address to bind (default 127.0.0.1)")
    p.add_argument("--port", type=int, help="port (default 8000; 0 picks a free one)")
    p.add_argument("--db", help="SQLAlchemy database URL (default an SQLite file in the data folder)")
    p.add_argument("--source", help="vehicle source: sim (default; idle until POST /api/session) or "
                                    "mavlink:URL (connect to that vehicle at start, e.g. mavlink:udpin:0.0.0.0:14550)")
    p.add_argument("--guidance", help="with --source mavlink:URL, who flies mode waypoint: vehicle (default; "
                                      "the mission is uploaded to it) or ground (this station's guidance "
                                      "sends setpoints to a vehicle without guidance of its own)")
    p.add_argument("--data-dir", help="data folder (default ./data)")
    p.set_defaults(func=run)


def settings_from(args: argparse.Namespace) -> Settings:
    """Settings from the environment with the given flags on top; SystemExit(2) naming a bad one."""
    given = {k: v for k, v in {"host": args.host, "port": args.port, "db": args.db, "source": args.source,
                               "guidance": getattr(args, "guidance", None),
                               "data_dir": getattr(args, "data_dir", None)}.items() if v is not None}
    try:
        settings = Settings(**given)
    except ValidationError as exc:
        _fail(one_line(exc))
    from server.db.engine import connection_problem, url_problem
    if problem := url_problem(settings.database_url()) or connection_problem(settings.database_url()):
        _fail(problem)
    from server.sources import SOURCES
    if settings.source.split(":", 1)[0] not in SOURCES or settings.source == "mavlink":
        _fail(f"source: unknown {settings.source!r} (expected sim or mavlink:URL)")
    if settings.source.startswith("mavlink:"):
        from server.sources.mavlink import live_request
        try:
            url = live_request(settings.source, settings.guidance).url
        except ValidationError as exc:
            _fail(f"source: {exc.errors()[0]['msg']}")
        if url.startswith(("udpin:", "udp:")):
            from telemetry.mavlink.link import check_port_free
            try:
                check_port_free(url)
            except OSError as exc:
                _fail(f"source: cannot listen on {url}: {exc.strerror}")
    elif settings.guidance != "vehicle":
        _fail(f"guidance: {settings.guidance} needs --source mavlink:URL (the simulator flies its own guidance)")
    return settings


def _fail(message: str) -> None:
    """Bad input: one line on stderr, exit status 2."""
    sys.stderr.write(f"airship-gs serve: error: {message}\n")
    raise SystemExit(2)


def uvicorn_config(app):
    """How the ground station runs on uvicorn (also used by the tests' live servers)."""
    import uvicorn

    # no permessage-deflate: compressing every sample once per client costs more CPU than it saves
    return uvicorn.Config(app, log_level="warning", ws_ping_interval=20.0, ws_per_message_deflate=False)


def run(args: argparse.Namespace) -> int:
    import uvicorn

    from server.app import create_app

    settings = settings_from(args)
    sock = socket.socket(socket.AF_INET6 if ":" in settings.host else socket.AF_INET)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((settings.host, settings.port))
    except OSError as exc:
        _fail(f"cannot bind {settings.host}:{settings.port}: {exc.strerror}")
    port = sock.getsockname()[1]
    app = create_app(settings, port=port)
    url = f"http://{settings.host}:{port}/"
    print(f"airship-gs: ground station at {url} (API docs {url}docs), data in {settings.data_dir}/", flush=True)
    if app.state.token_created:
        print(f"airship-gs: operator token (shown once, stored in {settings.data_dir}/operator-token): "
              f"{app.state.token}", flush=True)
    uvicorn.Server(uvicorn_config(app)).run(sockets=[sock])
    return 0
