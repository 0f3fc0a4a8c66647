"""schemathesis against /openapi.json of a real server: no request may get a 5xx (bounded: 3 examples
per operation, deterministic generation, about 30-45 s)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from .conftest import TOKEN, LiveServer


@pytest.mark.slow
def test_no_server_errors_for_generated_requests(tmp_path):
    cli = shutil.which("schemathesis") or str(Path(sys.executable).with_name("schemathesis"))
    with LiveServer(tmp_path) as live:
        with live.client() as api:  # the first session waits for the simulator's numba warm-up: not here
            assert api.post("/api/session", json={"source": "sim"}, timeout=120).status_code == 201
            assert api.delete("/api/session").status_code == 200
        out = subprocess.run(
            [cli, "run", f"{live.url}/openapi.json", "--checks", "not_a_server_error", "--max-examples", "3",
             "--generation-deterministic", "--workers", "1", "--request-timeout", "60", "--no-color",
             "-H", f"Authorization: Bearer {TOKEN}"],
            capture_output=True, text=True, timeout=240, cwd=tmp_path)  # its example database goes there
    summary = out.stdout[-3000:]
    assert out.returncode == 0, summary
    assert "Server error" not in out.stdout and " passed" in summary
