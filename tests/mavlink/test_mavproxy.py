"""MAVProxy, a ground station this project did not write, driving `airship-gs sitl` end to end over UDP
on 127.0.0.1, as its operator would type it on MAVProxy's console (stdin, headless: no map, no console
window): `wp load` of an ArduPilot WPL file (home row, TAKEOFF, waypoints, a DO_JUMP, CRLF line endings),
`wp list` reading it back item for item, `mode AUTO` flying it (HEARTBEAT AUTO, MISSION_CURRENT
advancing), `param set` accepted and read back, and a refused value answered by a STATUSTEXT naming
the limit. Both programs are real processes; every wait is on MAVProxy's output, with a deadline.
`MAVPROXY_TRANSCRIPT=path` keeps the transcript."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from tests.waiting import wait_until

from .conftest import free_udp_port

pytest.importorskip("MAVProxy", reason="MAVProxy is installed by `make test` (pip install --no-deps MAVProxy)")

REPO = Path(__file__).resolve().parents[2]
HOME = (-35.363261, 149.165230, 584.0)  # ArduPilot's SITL home (CMAC), as its autotest missions use
# An ArduPilot WPL mission as Mission Planner and MAVProxy write it: index, current, frame, command,
# param1-4, lat, lon, alt, autocontinue; row 0 the home (frame 0, AMSL), then frame 3 (relative).
WPL_ROWS = [
    (0, 1, 0, 16, 0, 0, 0, 0, HOME[0], HOME[1], HOME[2], 1),
    (1, 0, 3, 22, 0, 0, 0, 0, 0.0, 0.0, 3.0, 1),  # TAKEOFF to 3 m
    (2, 0, 3, 16, 0, 0, 0, 0, -35.363171, 149.165230, 3.0, 1),  # 10 m north
    (3, 0, 3, 16, 0, 0, 0, 0, -35.363171, 149.165340, 3.0, 1),  # 10 m east of it
    (4, 0, 0, 177, 2, 1, 0, 0, 0.0, 0.0, 0.0, 1),  # DO_JUMP to item 2, once more
    (5, 0, 3, 16, 0, 0, 0, 0, HOME[0], HOME[1], 3.0, 1),  # back over home
]
ITEM_LINE = re.compile(r"(\d+) (\d+) (-?\d+\.\d+) (-?\d+\.\d+) (-?\d+\.\d+) p1=(-?[\d.]+) p2=(-?[\d.]+) "
                       r"p3=(-?[\d.]+) p4=(-?[\d.]+) cur=\d auto=(\d)")


def write_wpl(path: Path) -> Path:
    lines = ["QGC WPL 110"] + ["\t".join(f"{v:.6f}" if isinstance(v, float) else str(v) for v in row)
                              for row in WPL_ROWS]
    path.write_bytes(("\r\n".join(lines) + "\r\n").encode())
    return path


class Console:
    """MAVProxy's console: its output read line by line on a thread (the transcript, with each command
    typed marked `>>`), commands written to its stdin."""

    def __init__(self, process: subprocess.Popen) -> None:
        self.process = process
        self.lines: list[str] = []
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        for line in self.process.stdout:
            self.lines.append(line.rstrip("\n"))

    def type(self, command: str) -> int:
        """Type a command; the index of the transcript's next line (where its answer starts)."""
        self.lines.append(f">> {command}")
        start = len(self.lines)
        self.process.stdin.write(command + "\n")
        self.process.stdin.flush()
        return start

    def expect(self, pattern: str, timeout_s: float, start: int = 0) -> re.Match:
        """The first match of `pattern` in a line from `start` on, waited for up to `timeout_s`."""
        regex = re.compile(pattern)

        def found() -> re.Match | None:
            return next((m for line in self.lines[start:] if (m := regex.search(line))), None)
        return wait_until(found, timeout_s, f"MAVProxy printing /{pattern}/; transcript tail: "
                                            f"{self.lines[-15:]}", interval_s=0.1)

    def transcript(self) -> str:
        return "\n".join(self.lines)


def _stop(process: subprocess.Popen) -> None:
    if process.stdin is not None:
        process.stdin.close()  # MAVProxy's console thread waits on it
    if process.poll() is None:
        process.terminate()
        try:
            process.wait(timeout=5)  # MAVProxy now and then hangs in its shutdown: then killed
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(timeout=20)


@pytest.fixture
def mavproxy(tmp_path):
    """`airship-gs sitl` sending to a UDP port on which MAVProxy listens; MAVProxy's Console."""
    port = free_udp_port()
    sitl = subprocess.Popen([sys.executable, "-m", "cli.main", "sitl", "--mavlink", f"udpout:127.0.0.1:{port}",
                             f"--origin={HOME[0]},{HOME[1]},{HOME[2]}", "--duration", "600"],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    proxy = subprocess.Popen([sys.executable, str(Path(sys.executable).with_name("mavproxy.py")),
                              "--master", f"udpin:127.0.0.1:{port}", "--state-basedir", str(tmp_path)],
                             cwd=tmp_path, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                             text=True, bufsize=1)
    console = Console(proxy)
    try:
        yield console
    finally:
        _stop(proxy)
        _stop(sitl)
        sitl_output = sitl.stdout.read()
        if path := os.environ.get("MAVPROXY_TRANSCRIPT"):
            Path(path).write_text(console.transcript() + "\n\n-- airship-gs sitl --\n" + sitl_output)


def test_mavproxy_loads_lists_and_flies_a_wpl_mission_and_sets_parameters(mavproxy, tmp_path):
    console = mavproxy
    console.expect(r"Detected vehicle 1:1", 90)
    console.expect(r"Received (\d+) parameters", 90)
    assert not any("FTP: request timed out" in line for line in console.lines)  # MAVFTP NAKed: no 12 s wait
    wpl = write_wpl(tmp_path / "mission.txt")

    start = console.type(f"wp load {wpl}")
    console.expect(rf"Loaded {len(WPL_ROWS)} waypoints from", 20, start)
    console.expect(rf"Sent all {len(WPL_ROWS)} waypoints", 30, start)
    assert console.expect(r"Got MISSION_ACK: (\w+): (\w+)", 30, start).groups() == ("TYPE_MISSION", "ACCEPTED")

    start = console.type("wp list")
    console.expect(rf"Requesting {len(WPL_ROWS)} waypoints", 20, start)
    console.expect(r"Saved \d+ waypoints to", 30, start)
    listed = [m.groups() for line in console.lines[start:] if (m := ITEM_LINE.search(line))][:len(WPL_ROWS)]
    assert len(listed) == len(WPL_ROWS)
    for row, item in zip(WPL_ROWS, listed):
        command, frame, lat, lon, alt, p1, p2, p3, p4, auto = item
        assert (int(command), int(frame), int(auto)) == (row[3], row[2], row[11]), (row, item)
        assert [float(v) for v in (lat, lon)] == pytest.approx(row[8:10], abs=2e-7), (row, item)
        assert [float(v) for v in (alt, p1, p2, p3, p4)] == pytest.approx([row[10], *row[4:8]], abs=1e-3)

    start = console.type("mode AUTO")
    console.expect(r"\bAUTO> ", 20, start)  # the prompt names the HEARTBEAT's mode
    console.expect(r"Mode Waypoint \(custom_mode 5\)", 20, start)  # the SITL's STATUSTEXT
    console.expect(r"waypoint 2\b", 120, start)  # MISSION_CURRENT: the TAKEOFF climb done, flying to item 2
    console.expect(r"waypoint 3\b", 120, start)

    start = console.type("param set LLC_ROLL_P 0.05")
    console.expect(r"AP: gains", 20, start)  # the SITL's controller took it (after its PARAM_VALUE echo)
    start = console.type("param show LLC_ROLL_P")
    assert float(console.expect(r"LLC_ROLL_P\s+(\d+\.\d+)", 20, start).group(1)) == pytest.approx(0.05)

    start = console.type("param set LLC_ROLL_P 999")
    console.expect(r"AP: LLC_ROLL_P: 999 is out of range \[0, 2\]", 20, start)  # then the echo of 0.05
    start = console.type("param show LLC_ROLL_P")
    assert float(console.expect(r"LLC_ROLL_P\s+(\d+\.\d+)", 20, start).group(1)) == pytest.approx(0.05)
