"""The GUI connecting to a MAVLink vehicle without guidance of its own (the SITL with
--no-guidance) and choosing the ground station's guidance: real server, real SITL over UDP on
127.0.0.1, Debian's headless chromium."""

from __future__ import annotations

import subprocess
import sys

from conftest import REPO_ROOT, Page

from bench.gui_harness import GuiServer
from tests.mavlink.conftest import free_udp_port

MISSION = [[0.0, 0.0, -2.0], [8.0, 0.0, -3.0], [12.0, 8.0, -3.0]]


def test_the_gui_connects_a_vehicle_without_guidance_and_the_ground_guidance_flies_it(browser, tmp_path):
    port = free_udp_port()
    sitl = subprocess.Popen([sys.executable, "-m", "cli.main", "sitl", "--mavlink", f"udpout:127.0.0.1:{port}",
                             "--no-guidance"], cwd=REPO_ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        with GuiServer(tmp_path / "server") as server:
            gui = Page(browser, server, server.token)
            page = gui.page
            page.select_option("#source-kind", "mavlink")
            assert page.is_visible("#mavlink-guidance") and not page.is_visible("#sim-preset")
            page.fill("#mavlink-url", f"udpin:127.0.0.1:{port}")
            page.select_option("#mavlink-guidance", "ground")
            page.click("#btn-connect")
            page.wait_for_function("document.getElementById('link-status').textContent === 'link ok'", timeout=30000)
            assert server.call("GET", "/api/session").json()["link"]["guidance"]["where"] == "ground"
            page.wait_for_function("document.getElementById('sim-controls').hidden")
            assert not page.is_visible("#sim-controls")  # a real vehicle: no pause, warp or wind

            mission_id = server.call("POST", "/api/missions", json={"name": "short", "waypoints": MISSION}).json()["id"]
            assert server.call("POST", "/api/session/mission", json={"mission_id": mission_id}).status_code == 200
            page.wait_for_function("window.airshipGs.state.latest?.mode === 'waypoint'", timeout=15000)
            page.wait_for_function(
                "document.getElementById('active-controller').textContent.includes('here, by setpoints')", timeout=5000)
            page.wait_for_function("window.airshipGs.state.latest?.yaw_d_deg !== null", timeout=5000)
            gui.screenshot("fly-ground-guidance")
            assert server.call("GET", "/api/session").json()["link"]["counters"]["guidance_setpoints_sent"] > 0
            assert gui.errors == []
            gui.context.close()
    finally:
        sitl.terminate()
        sitl.wait(20)
