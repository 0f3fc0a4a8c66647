"""A real ground-station server and Debian's headless Chromium, for the GUI tests and the GUI benchmark.

`GuiServer` runs `airship-gs serve` as a subprocess on a free 127.0.0.1 port with its own data folder
and operator token; `launch_chromium` starts /usr/bin/chromium through Playwright (never a downloaded
browser).
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import httpx

CHROMIUM_PATH = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]
REPO_ROOT = Path(__file__).resolve().parents[1]
START_TIMEOUT_S = 300.0   # a fresh clone compiles the numba kernels at the first start


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class GuiServer:
    """`airship-gs serve` on 127.0.0.1 with a data folder of its own; use as a context manager."""

    def __init__(self, data_dir: Path, token: str = "gui-test-token", log_path: Path | None = None) -> None:
        self.data_dir = Path(data_dir)
        self.token = token
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.log_path = log_path or self.data_dir / "server.log"
        self.proc: subprocess.Popen | None = None
        self.client = httpx.Client(base_url=self.url, timeout=120.0)

    def __enter__(self) -> GuiServer:
        self.data_dir.mkdir(parents=True, exist_ok=True)
        env = {**os.environ, "AIRSHIP_GS_TOKEN": self.token, "AIRSHIP_GS_DATA_DIR": str(self.data_dir)}
        log = open(self.log_path, "wb")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "cli.main", "serve", "--host", "127.0.0.1", "--port", str(self.port)],
            cwd=REPO_ROOT, env=env, stdout=log, stderr=subprocess.STDOUT)
        deadline = time.monotonic() + START_TIMEOUT_S
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"server exited with {self.proc.returncode}: {self.log_path.read_text()[-2000:]}")
            try:
                if self.client.get("/api/health").status_code == 200:
                    return self
            except httpx.TransportError:
                pass
            time.sleep(0.2)
        self.__exit__(None, None, None)
        raise RuntimeError(f"server did not answer /api/health within {START_TIMEOUT_S:g} s")

    def __exit__(self, *exc: Any) -> None:
        self.client.close()
        if self.proc and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)

    def call(self, method: str, path: str, **kwargs: Any) -> httpx.Response:
        """One REST call with the operator token."""
        headers = {"Authorization": f"Bearer {self.token}", **kwargs.pop("headers", {})}
        return self.client.request(method, path, headers=headers, **kwargs)

    def start_sim(self, **body: Any) -> dict:
        """Start a simulator session (stopping a running one first) and wait for its first samples."""
        if self.call("GET", "/api/session").json().get("active"):
            self.call("DELETE", "/api/session")
        res = self.call("POST", "/api/session", json={"source": "sim", **body})
        res.raise_for_status()
        return res.json()


def launch_chromium(playwright: Any) -> Any:
    """Debian's chromium, headless, through Playwright."""
    return playwright.chromium.launch(executable_path=CHROMIUM_PATH, args=CHROMIUM_ARGS)
