"""A client we did not write: pymavlink's own mavutil and mavwp (in a separate process) connect to
the SITL, see its HEARTBEAT, read its parameters, upload a mission with the legacy MISSION_ITEM
protocol and read it back."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from telemetry.mavlink.params import PARAMS

from .conftest import free_udp_port

REPO = Path(__file__).resolve().parents[2]

CLIENT = textwrap.dedent("""
    import json, os, sys, time
    os.environ["MAVLINK20"] = "1"
    from pymavlink import mavutil, mavwp
    m = mavutil.mavlink_connection(sys.argv[1], source_system=255, dialect="common")
    hb = m.wait_heartbeat(timeout=120)
    out = {"type": hb.type, "autopilot": hb.autopilot, "system": m.target_system}
    m.param_fetch_all()
    params, deadline = {}, time.time() + 20
    while time.time() < deadline:
        msg = m.recv_match(type="PARAM_VALUE", blocking=True, timeout=1)
        if msg is not None:
            params[msg.param_id] = msg.param_value
            if len(params) == msg.param_count:
                break
    out["params"] = params
    loader = mavwp.MAVWPLoader(target_system=m.target_system, target_component=m.target_component)
    for seq, (lat, lon, alt) in enumerate([(45.5049, -73.5772, 3.0), (45.5052, -73.5772, 4.0)]):
        loader.add(mavutil.mavlink.MAVLink_mission_item_message(
            m.target_system, m.target_component, seq, mavutil.mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
            mavutil.mavlink.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, 0, lat, lon, alt))
    m.waypoint_count_send(loader.count())
    deadline = time.time() + 20
    while time.time() < deadline:
        msg = m.recv_match(type=["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"], blocking=True, timeout=1)
        if msg is None:
            continue
        if msg.get_type() == "MISSION_ACK":
            out["upload_ack"] = msg.type
            break
        m.mav.send(loader.wp(msg.seq))
    m.waypoint_request_list_send()
    count = m.recv_match(type="MISSION_COUNT", blocking=True, timeout=10).count
    items = []
    for seq in range(count):
        m.waypoint_request_send(seq)
        item = m.recv_match(type="MISSION_ITEM", blocking=True, timeout=10)
        items.append([item.seq, item.command, round(item.x, 7), round(item.y, 7), round(item.z, 2)])
    out["mission"] = items
    print(json.dumps(out))
""")


@pytest.mark.slow
def test_pymavlink_tools_read_the_sitl(tmp_path):
    port = free_udp_port()
    script = tmp_path / "client.py"
    script.write_text(CLIENT)
    sitl = subprocess.Popen([sys.executable, "-m", "cli.main", "sitl", "--mavlink", f"udpout:127.0.0.1:{port}"],
                            cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        client = subprocess.run([sys.executable, str(script), f"udpin:127.0.0.1:{port}"],
                                capture_output=True, text=True, timeout=180, env={"PATH": ""})
    finally:
        sitl.terminate()
        sitl.communicate(timeout=20)
    assert client.returncode == 0, client.stderr
    out = json.loads(client.stdout.splitlines()[-1])
    assert out["type"] == 7 and out["system"] == 1  # MAV_TYPE_AIRSHIP
    assert sorted(out["params"]) == sorted(PARAMS)  # every LLC_*, FLT_* and HLC_* parameter
    assert out["params"]["LLC_HGT_P"] == pytest.approx(0.7) and out["params"]["HLC_SWITCH_R"] == 4.0
    assert out["upload_ack"] == 0  # MAV_MISSION_ACCEPTED
    expected = [[0, 16, 45.5049, -73.5772, 3.0], [1, 16, 45.5052, -73.5772, 4.0]]
    for item, want in zip(out["mission"], expected, strict=True):  # legacy MISSION_ITEM: float32 lat/lon
        assert item == pytest.approx(want, abs=1e-5)
