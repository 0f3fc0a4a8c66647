"""A real `airship-gs serve` process for the benches: a free port, a scratch data folder, a token."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

import httpx

TOKEN = "bench-token"


@contextmanager
def running_server(data_dir: Path | None = None):
    """Yield (base URL, httpx client with the token, process id) of a fresh server; stop it afterwards."""
    with tempfile.TemporaryDirectory() as scratch:
        data = data_dir or Path(scratch)
        env = {**os.environ, "AIRSHIP_GS_TOKEN": TOKEN}
        proc = subprocess.Popen([sys.executable, "-m", "cli.main", "serve", "--port", "0", "--data-dir", str(data)],
                                stdout=subprocess.PIPE, text=True, env=env)
        try:
            line = proc.stdout.readline()
            url = line.split(" at ")[1].split("/ ")[0].rstrip("/")
            client = httpx.Client(base_url=url, headers={"Authorization": f"Bearer {TOKEN}"}, timeout=120)
            deadline = time.monotonic() + 300  # a fresh clone compiles the numba kernels first
            while True:
                try:
                    if client.get("/api/health").json()["warmed_up"]:
                        break
                except httpx.TransportError:
                    pass
                if time.monotonic() > deadline:
                    raise RuntimeError("the server did not come up")
                time.sleep(0.1)
            yield url, client, proc.pid
        finally:
            proc.terminate()
            proc.wait(30)


def load_average() -> str:
    one, five, _ = os.getloadavg()
    return f"load average {one:.2f} (1 min), {five:.2f} (5 min) on {os.cpu_count()} cores"


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process so far (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
