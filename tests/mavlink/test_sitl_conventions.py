"""`airship-gs sitl` speaking the conventions real ground stations use, over real UDP on 127.0.0.1
with pymavlink frames: a southern/western origin on the command line (a negative number after
`--origin`, with or without `=`) is the one the SITL reports."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from .conftest import free_udp_port

REPO = Path(__file__).resolve().parents[2]


def _connection(url: str):
    os.environ["MAVLINK20"] = "1"
    from pymavlink import mavutil

    return mavutil.mavlink_connection(url, source_system=255, dialect="common")


@pytest.mark.parametrize("origin_args", [["--origin=-35.36,149.16,584"], ["--origin", "-35.36,149.16,584"]],
                         ids=["equals", "space"])
def test_sitl_with_a_negative_origin_reports_it(origin_args):
    port = free_udp_port()
    gcs = _connection(f"udpin:127.0.0.1:{port}")
    sitl = subprocess.Popen([sys.executable, "-m", "cli.main", "sitl", "--mavlink", f"udpout:127.0.0.1:{port}",
                             *origin_args, "--duration", "60"],
                            cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        position = gcs.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=60)
    finally:
        sitl.terminate()
        _, err = sitl.communicate(timeout=20)
        gcs.close()
    assert position is not None, err
    assert position.lat / 1e7 == pytest.approx(-35.36, abs=1e-4)
    assert position.lon / 1e7 == pytest.approx(149.16, abs=1e-4)
