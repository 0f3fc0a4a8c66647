"""GuidanceRunner: for the same measurements it returns what the FlightController's waypoint mode
hands its LLC, and reports the same waypoint events."""

from __future__ import annotations

import math

import numpy as np
import pytest
from control_testkit import meas

from control.controller import FlightController
from control.guidance import GuidanceConfig
from control.guidance_runner import SETPOINT_INDEX, GuidanceRunner
from control.layout import S_YAW_RATE

WAYPOINTS = [[0.0, 0.0, -2.0], [8.0, 0.0, -3.0], [8.0, 8.0, -3.0]]
DT = 0.02


def measurements(n: int = 1500):
    """A wobbly flight north then east past the waypoints (1 m/s), then drifting: switches, done, hover."""
    for k in range(n):
        t = k * DT
        north, east = min(t, 10.0), max(t - 10.0, 0.0)
        vn, ve = (1.0, 0.0) if t < 10.0 else (0.0, 1.0)
        yaw = math.atan2(ve, vn) + 0.1 * math.sin(t)
        yield meas(height=2.0 + 0.05 * t % 1.5, roll=0.02 * math.sin(3 * t), pitch=0.05 * math.cos(t),
                   yaw=yaw, vn=vn, ve=ve, vd=-0.05, north=north, east=east + 0.3 * math.sin(t / 2),
                   r=0.1 * math.cos(t))


@pytest.mark.parametrize("law", ["dynamic", "ghost"])
def test_runner_setpoints_equal_the_controllers_waypoint_mode(law):
    config = GuidanceConfig(law=law)
    fc = FlightController(guidance=config)
    fc.waypoint(WAYPOINTS, t=0.0)
    fc.drain_events()
    runner = GuidanceRunner(WAYPOINTS, config)
    setp = fc.kernel_state().setp
    targets = set()
    for k, m in enumerate(measurements()):
        fc.tick(m, k * DT)
        got = runner.step(m, DT)  # the controller's dt: ticks on the grid are a period apart
        for key, index in SETPOINT_INDEX.items():
            assert got[key] == setp[index], (k, key)  # bit for bit: the same kernel on the same arrays
        assert math.isnan(setp[S_YAW_RATE])
        assert runner.target == fc.sample()["wp_index"]
        targets.add(runner.target)
        expected = [{k2: v for k2, v in e.items() if k2 != "t"} for e in fc.drain_events()]
        assert runner.drain_events() == expected
    assert runner.done and fc.status()["mission_complete"]
    assert targets == {1, 2}


def test_runner_carries_short_steps_resumes_and_refuses_bad_dt():
    runner = GuidanceRunner(WAYPOINTS)
    m = meas(height=2.0, north=1.0)
    first = runner.step(m, 0.02)
    assert first["height_m"] == pytest.approx(2.0, abs=0.01) and first["u_mps"] == 1.0
    assert runner.step(m, 0.0) == first  # a burst: not integrated, carried
    runner.step(m, 0.02)
    assert runner.target == 1 and not runner.done
    runner.resume()
    resumed = runner.step(meas(height=5.0, yaw=1.0, north=1.0), 0.02)
    assert resumed["height_m"] == pytest.approx(5.0, abs=0.05)  # from the measured state again
    assert resumed["yaw_rad"] == pytest.approx(1.0, abs=0.01)
    with pytest.raises(ValueError, match="dt"):
        runner.step(m, float("nan"))
    assert np.isnan(GuidanceRunner(WAYPOINTS).track_errors()[1])
