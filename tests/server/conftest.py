"""Real servers for the server tests: uvicorn on 127.0.0.1 (a free port), an SQLite file in tmp_path
or a database on a throwaway PostgreSQL cluster (tests/postgres.py).

A module (or test) marked `@pytest.mark.backends("sqlite", "postgresql")` runs its tests that use
`backend` (through `server` or `database_url`) once per backend named: a test parameter.
"""

from __future__ import annotations

import socket
import threading
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
import uvicorn

from cli.serve import uvicorn_config
from server.app import create_app
from server.settings import Settings
from tests.postgres import Cluster, running_cluster
from tests.waiting import wait_until

TOKEN = "test-operator-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
WARM_UP_S = 300.0
BACKENDS = ("sqlite", "postgresql")


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "backends(*names): run the tests that use `backend` on each database "
                                       "named (default both: sqlite, postgresql)")


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    marker = metafunc.definition.get_closest_marker("backends")
    if marker is not None and "backend" in metafunc.fixturenames:
        metafunc.parametrize("backend", marker.args or BACKENDS, indirect=True, scope="module")


@pytest.fixture(scope="session")
def postgres() -> Iterator[Cluster]:
    """One throwaway PostgreSQL cluster for the whole run, stopped at its end."""
    with running_cluster() as cluster:
        yield cluster


@pytest.fixture(scope="module")
def backend(request: pytest.FixtureRequest) -> str:
    """The database of the module's server: "sqlite" unless marked `backends`."""
    return getattr(request, "param", "sqlite")


def fresh_database(request: pytest.FixtureRequest, backend: str) -> str | None:
    """A new empty database's URL on `backend`: None for SQLite (the data folder's file)."""
    if backend == "sqlite":
        return None
    return request.getfixturevalue("postgres").new_database()


@pytest.fixture
def database_url(request: pytest.FixtureRequest, backend: str, tmp_path: Path) -> str:
    """A new empty database for one test: an SQLite file in tmp_path or a PostgreSQL database."""
    return fresh_database(request, backend) or f"sqlite:///{tmp_path}/gs.sqlite3"


class LiveServer:
    """uvicorn serving `create_app(settings)` on its own thread (the app's event loop lives there)."""

    def __init__(self, data_dir: Path, sources: dict | None = None, **settings) -> None:
        settings.setdefault("token", TOKEN)
        self.settings = Settings(data_dir=data_dir, **settings)
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self.app = create_app(self.settings, sources=sources, port=self.port)
        self.url = f"http://127.0.0.1:{self.port}"
        self.ws_url = f"ws://127.0.0.1:{self.port}"
        self._server = uvicorn.Server(uvicorn_config(self.app))
        self._thread = threading.Thread(target=self._server.run, kwargs={"sockets": [self.sock]}, daemon=True)

    def __enter__(self) -> LiveServer:
        self._thread.start()
        # a fresh clone compiles the numba kernels first
        wait_until(lambda: not self._thread.is_alive() or (self._server.started and self.app.state.runtime.warmed_up()),
                   WARM_UP_S, "the server to start and warm up its sources")
        if not self._thread.is_alive():
            raise RuntimeError("the server's thread ended before it started")
        return self

    def __exit__(self, *exc) -> None:
        self._server.should_exit = True
        self._thread.join(30)

    def client(self, token: str | None = TOKEN) -> httpx.Client:
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        return httpx.Client(base_url=self.url, headers=headers, timeout=30)


@pytest.fixture(scope="module")
def server(request: pytest.FixtureRequest, backend: str, tmp_path_factory) -> Iterator[LiveServer]:
    folder = tmp_path_factory.mktemp("gs")
    with LiveServer(folder, db=fresh_database(request, backend)) as live:
        yield live


@pytest.fixture
def api(server: LiveServer) -> Iterator[httpx.Client]:
    with server.client() as client:
        yield client


@pytest.fixture
def sim(api: httpx.Client) -> Iterator[dict]:
    """A running simulator session (stopped afterwards, if still running)."""
    r = api.post("/api/session", json={"source": "sim"})
    assert r.status_code == 201, r.text
    yield r.json()
    if api.get("/api/session").json()["active"]:
        assert api.delete("/api/session").status_code == 200
