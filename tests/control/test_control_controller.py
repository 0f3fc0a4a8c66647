"""FlightController: modes, bumpless hand-overs, frozen averaging, failsafe, events, status."""

import math

import numpy as np
import pytest
from control_testkit import DT, meas

from control.controller import FlightController
from control.gains import GainSet
from telemetry.columns import COLUMNS

HOVER = meas(height=4.0)


def ticks(fc, m, t0, n):
    """n ticks at a constant measurement from t0; returns the last command and the next time."""
    cmd = None
    for k in range(n):
        cmd = fc.tick(m, t0 + k * DT)
    return cmd, t0 + n * DT


def types(events):
    return [e["type"] for e in events]


# ----- idle and manual --------------------------------------------------------------------------

def test_starts_idle_with_zero_command_and_no_setpoints():
    fc = FlightController()
    cmd = fc.tick(HOVER, 0.0)
    np.testing.assert_array_equal(cmd, 0.0)
    s = fc.sample()
    assert s["mode"] == "idle" and s["height_d_m"] is None and s["wp_index"] is None
    assert set(s) <= set(COLUMNS)


def test_manual_holds_the_given_command():
    fc = FlightController()
    fc.manual([1, 2, 3, 4], [0.1, -0.2, 0.3, 0.0], t=0.0)
    cmd, _ = ticks(fc, HOVER, 0.0, 3)
    np.testing.assert_allclose(cmd, [1, 2, 3, 4, 0.1, -0.2, 0.3, 0.0])
    assert fc.sample()["servo2_cmd_deg"] == pytest.approx(math.degrees(-0.2))


@pytest.mark.parametrize("thrust,servo,field", [
    ([1, 2, 3], [0, 0, 0, 0], "thrust_n"),
    ([1, 2, 3, 11], [0, 0, 0, 0], "thrust_n[3]"),
    ([1, 2, 3, -1], [0, 0, 0, 0], "thrust_n[3]"),
    ([1, 2, 3, 4], [0, 0, 2.0, 0], "servo_rad[2]"),
    ([1, 2, math.nan, 4], [0, 0, 0, 0], "thrust_n[2]"),
])
def test_bad_manual_command_is_rejected_and_changes_nothing(thrust, servo, field):
    fc = FlightController()
    fc.drain_events()
    with pytest.raises(ValueError, match=field.replace("[", r"\[").replace("]", r"\]")):
        fc.manual(thrust, servo)
    assert fc.mode == "idle" and fc.drain_events() == []


# ----- closed loop and hand-overs ---------------------------------------------------------------

def test_manual_to_closed_loop_continues_the_command():
    fc = FlightController()
    up, forward = np.array([2.0, 1.6, 1.6, 2.0]), np.full(4, 0.25)
    fc.manual(np.hypot(forward, up), np.arctan2(forward, up), t=0.0)
    m = meas(height=3.0, pitch=0.02, yaw=2.0, vn=0.1 * math.cos(2.0), ve=0.1 * math.sin(2.0))
    manual_cmd, t = ticks(fc, m, 0.0, 10)
    fc.closed_loop(t=t)  # setpoints from the measured state
    first = fc.tick(m, t)
    np.testing.assert_allclose(first, manual_cmd, atol=1e-9)
    s = fc.sample()
    assert s["height_d_m"] == pytest.approx(3.0) and s["yaw_d_deg"] == pytest.approx(math.degrees(2.0))
    assert s["u_d_mps"] == pytest.approx(0.1 * math.cos(0.02))


def test_given_setpoints_win_over_the_measured_state_and_updates_are_partial():
    fc = FlightController()
    fc.closed_loop({"height_m": 5.0}, t=0.0)
    ticks(fc, meas(height=4.0, yaw=0.5), 0.0, 2)
    s = fc.sample()
    assert s["height_d_m"] == 5.0 and s["yaw_d_deg"] == pytest.approx(math.degrees(0.5))
    fc.closed_loop({"u_mps": 0.8}, t=0.04)  # already in closed loop: a partial update
    ticks(fc, meas(height=4.2, yaw=0.6), 0.04, 1)
    s = fc.sample()
    assert (s["height_d_m"], s["u_d_mps"]) == (5.0, 0.8)
    assert s["yaw_d_deg"] == pytest.approx(math.degrees(0.5))  # kept, not re-captured
    with pytest.raises(ValueError, match="height_m"):
        fc.set_setpoints({"height_m": -3.0})
    with pytest.raises(ValueError, match="heigt_m"):
        fc.set_setpoints({"heigt_m": 3.0})
    assert fc.sample()["height_d_m"] == 5.0


def test_setpoints_outside_closed_loop_are_refused():
    fc = FlightController()
    with pytest.raises(ValueError, match="closed_loop"):
        fc.set_setpoints({"height_m": 3.0})


def test_idle_to_closed_loop_starts_with_the_hover_trim():
    fc = FlightController()
    ticks(fc, meas(height=0.0), 0.0, 5)
    fc.closed_loop({"height_m": 0.0}, t=0.1)
    cmd = fc.tick(meas(height=0.0), 0.1)
    np.testing.assert_allclose(cmd[:4], 6.91 / 4)
    assert fc.i_terms()["height"] == pytest.approx(6.91 / 4)


def test_yaw_rate_setpoint_switches_loops_and_back():
    fc = FlightController()
    fc.closed_loop({"height_m": 4.0}, t=0.0)
    ticks(fc, HOVER, 0.0, 5)
    fc.set_setpoints({"yaw_rate_rps": math.radians(40)})
    _, t = ticks(fc, meas(height=4.0, yaw=1.0, r=0.7), 0.1, 5)
    assert fc.sample()["yaw_rate_d_dps"] == pytest.approx(40.0)
    fc.set_setpoints({"yaw_rate_rps": None})
    fc.tick(meas(height=4.0, yaw=1.3, r=0.7), t)
    s = fc.sample()
    assert s["yaw_rate_d_dps"] is None and s["yaw_d_deg"] == pytest.approx(math.degrees(1.3))



def test_a_yaw_setpoint_alone_returns_from_the_yaw_rate_loop_to_the_yaw_loop():
    """The REST setpoints, a scenario's closed_loop phase and the MAVLink yaw target all mean it."""
    fc = FlightController()
    fc.closed_loop({"height_m": 4.0}, t=0.0)
    fc.set_setpoints({"yaw_rate_rps": math.radians(40)})
    _, t = ticks(fc, meas(height=4.0, yaw=1.0, r=0.7), 0.0, 5)
    fc.set_setpoints({"yaw_rad": 0.5})
    fc.tick(meas(height=4.0, yaw=1.3, r=0.7), t)
    s = fc.sample()
    assert s["yaw_rate_d_dps"] is None and s["yaw_d_deg"] == pytest.approx(math.degrees(0.5))
    fc.set_setpoints({"yaw_rad": 0.2, "yaw_rate_rps": math.radians(10)})  # both: the rate wins
    fc.tick(meas(height=4.0, yaw=1.3, r=0.7), t + DT)
    assert fc.sample()["yaw_rate_d_dps"] == pytest.approx(10.0)

# ----- frozen -----------------------------------------------------------------------------------

def test_frozen_holds_the_average_of_the_last_seconds():
    fc = FlightController()
    t = 0.0
    for k in range(200):  # thrust 1 then 3: the last 1 s (50 commands) averages 3
        fc.manual([1.0 if k < 150 else 3.0] * 4, [0.0] * 4, t=t)
        fc.tick(HOVER, t)
        t += DT
    fc.frozen(2.0)  # 2 s: 50 at 1 N, 50 at 3 N
    cmd, _ = ticks(fc, HOVER, t, 3)
    np.testing.assert_allclose(cmd[:4], 2.0)
    np.testing.assert_allclose(cmd[4:], 0.0, atol=1e-15)


def test_frozen_averages_force_vectors_and_takes_a_servo_override():
    fc = FlightController()
    fc.manual([2.0] * 4, [0.0] * 4, t=0.0)
    fc.tick(HOVER, 0.0)
    fc.manual([2.0] * 4, [math.pi / 2] * 4, t=0.02)
    fc.tick(HOVER, 0.02)
    fc.frozen(0.05)  # the two commands: mean vector (1, 1)
    cmd = fc.tick(HOVER, 0.04)
    np.testing.assert_allclose(cmd, [math.sqrt(2)] * 4 + [math.pi / 4] * 4)
    fc.manual([2.0] * 4, [0.0] * 4, t=0.06)
    fc.tick(HOVER, 0.06)
    fc.frozen(0.04, servo_override_rad=[0.0] * 4)  # sec 4.2.7: the average up-thrust, servos 0
    cmd = fc.tick(HOVER, 0.08)
    # window (0.02, 0.06]: frozen (sqrt2 at 45 deg, up 1) and manual (2 up): mean up 1.5
    np.testing.assert_allclose(cmd, [1.5] * 4 + [0.0] * 4)
    with pytest.raises(ValueError, match="average_s"):
        fc.frozen(100.0)


def test_frozen_after_closed_loop_hover_keeps_the_average_closed_loop_command():
    fc = FlightController()
    fc.closed_loop({"height_m": 4.0}, t=0.0)
    cmd, t = ticks(fc, HOVER, 0.0, 100)
    fc.frozen(1.0)
    frozen, _ = ticks(fc, meas(height=3.0, yaw=1.0), t, 5)  # no reaction to the state
    np.testing.assert_allclose(frozen, cmd, atol=1e-6)
    assert fc.sample()["height_d_m"] is None


# ----- failsafe ---------------------------------------------------------------------------------

def test_streamed_setpoints_that_stop_trigger_the_failsafe():
    fc = FlightController(failsafe_timeout_s=1.0)
    fc.closed_loop({"height_m": 6.0, "u_mps": 1.0, "yaw_rad": 0.5}, streamed=True, t=0.0)
    _, t = ticks(fc, HOVER, 0.0, 50)  # up to t = 0.98
    assert not fc.failsafe and "failsafe" not in types(fc.drain_events())
    fc.tick(meas(height=4.4, yaw=0.3), 1.0)  # 1.0 s: not longer than the timeout
    assert not fc.failsafe
    fc.tick(meas(height=4.4, yaw=0.3), 1.02)
    assert fc.failsafe
    events = [e for e in fc.drain_events() if e["type"] == "failsafe"]
    assert len(events) == 1 and events[0]["t"] == 1.02
    assert events[0]["height_m"] == pytest.approx(4.4) and "zero forward speed" in events[0]["message"]
    s = fc.sample()
    assert s["height_d_m"] == pytest.approx(4.4) and s["u_d_mps"] == 0.0
    assert s["yaw_d_deg"] == pytest.approx(math.degrees(0.3)) and s["mode"] == "closed_loop"
    fc.tick(meas(height=4.0, yaw=0.0), 1.04)  # holds what it captured
    assert fc.sample()["height_d_m"] == pytest.approx(4.4)
    fc.set_setpoints({"u_mps": 0.5}, streamed=True, t=1.06)
    assert not fc.failsafe and types(fc.drain_events()) == ["failsafe_cleared"]
    fc.tick(HOVER, 1.06)
    s = fc.sample()
    assert s["u_d_mps"] == 0.5 and s["height_d_m"] == pytest.approx(4.4)


def test_one_shot_setpoints_never_time_out():
    fc = FlightController()
    fc.closed_loop({"height_m": 6.0}, t=0.0)
    ticks(fc, HOVER, 0.0, 200)
    assert not fc.failsafe and fc.sample()["height_d_m"] == 6.0


def test_streamed_setpoints_need_their_time():
    with pytest.raises(ValueError, match="t:"):
        FlightController().closed_loop({"height_m": 6.0}, streamed=True)


# ----- gains and i-terms ------------------------------------------------------------------------

def test_gain_change_emits_old_and_new_and_is_bumpless():
    m = meas(height=4.0, vd=0.1, q=0.01)
    fc, twin = FlightController(), FlightController()
    for c in (fc, twin):
        c.closed_loop({"height_m": 4.5, "pitch_rad": 0.05}, t=0.0)
        _, t = ticks(c, m, 0.0, 20)
    fc.drain_events()
    fc.set_gains({"height": {"P": 0.3, "D": 0.5}}, t=t)
    assert fc.drain_events() == [{"type": "gains", "t": t, "changes": [
        {"loop": "height", "term": "P", "old": 0.7, "new": 0.3},
        {"loop": "height", "term": "D", "old": 1.5, "new": 0.5}]}]
    np.testing.assert_allclose(fc.tick(m, t), twin.tick(m, t), atol=1e-12)
    with pytest.raises(ValueError, match="height.P"):
        fc.set_gains({"height": {"P": -1}})
    assert fc.gains.gain("height", "P") == 0.3 and fc.drain_events() == []
    fc.set_gains(GainSet.preset("as_in_8"))
    assert fc.gains == GainSet.preset("as_in_8")


def test_set_and_reset_i_terms():
    fc = FlightController()
    fc.set_i_terms({"height": 2.0, "pitch": 0.1}, t=0.0)
    assert fc.i_terms()["height"] == 2.0 and fc.i_terms()["pitch"] == 0.1
    with pytest.raises(ValueError, match="heigt"):
        fc.set_i_terms({"heigt": 1.0})
    with pytest.raises(ValueError, match="height"):
        fc.set_i_terms({"height": 50.0})
    fc.reset_i_terms()
    assert fc.i_terms() == {"roll": 0.0, "pitch": 0.0, "yaw": 0.0, "speed": 0.0,
                            "height": pytest.approx(6.91 / 4), "yaw_rate": 0.0}


# ----- waypoint mode ----------------------------------------------------------------------------

def test_waypoint_mode_events_and_log_fields():
    wps = [[0, 0, -4], [0, 20, -4], [20, 20, -4]]
    fc = FlightController()
    fc.closed_loop({"height_m": 4.0}, t=0.0)
    _, t = ticks(fc, HOVER, 0.0, 5)
    fc.waypoint(wps, {"law": "ghost"}, t=t)
    events = fc.drain_events()
    assert {"type": "mode", "t": t, "from": "closed_loop", "to": "waypoint"} in events
    assert "guidance" in types(events)
    fc.tick(meas(north=1.0, east=5.0, height=4.0), t)
    s = fc.status()
    assert s["wp_index"] == 1 and s["xtrack_m"] == pytest.approx(-1.0) and s["vtrack_m"] == 0.0
    assert s["guidance_law"] == "ghost" and s["u_d_mps"] == 1.0
    fc.tick(meas(north=0.5, east=17.0, height=4.0), t + DT)  # within 4 m of waypoint 1
    reached = fc.drain_events()
    assert reached[0]["type"] == "waypoint_reached" and reached[0]["index"] == 1
    fc.tick(meas(north=18.0, east=20.0, height=4.0), t + 2 * DT)  # last waypoint
    assert types(fc.drain_events()) == ["waypoint_reached", "mission_complete"]
    s = fc.status()
    assert s["mission_complete"] and s["u_d_mps"] == 0.0 and s["xtrack_m"] is None
    assert s["wp_index"] == 2
    with pytest.raises(ValueError, match="waypoints"):
        fc.waypoint([[0, 0]])


def test_tick_rejects_bad_input():
    fc = FlightController()
    with pytest.raises(ValueError, match="meas"):
        fc.tick(np.zeros(11), 0.0)
    bad = HOVER.copy()
    bad[3] = math.nan
    with pytest.raises(ValueError, match="meas"):
        fc.tick(bad, 0.0)
    fc.tick(HOVER, 1.0)
    with pytest.raises(ValueError, match="t:"):
        fc.tick(HOVER, 0.5)


def test_mode_events_in_order():
    fc = FlightController()
    fc.manual([1] * 4, [0] * 4, t=0.0)
    fc.closed_loop(t=1.0)
    fc.idle(t=2.0)
    assert [(e["from"], e["to"], e["t"]) for e in fc.drain_events()] == [
        ("idle", "manual", 0.0), ("manual", "closed_loop", 1.0), ("closed_loop", "idle", 2.0)]


def test_frozen_history_keeps_only_the_last_seconds():
    fc = FlightController(history_s=1.0)
    for k in range(200):  # 4 s of commands ramping 0.01 N per tick
        fc.manual([0.01 * k] * 4, [0.0] * 4, t=k * DT)
        fc.tick(HOVER, k * DT)
    fc.frozen(1.0)  # the last 50 commands: 1.50 .. 1.99 N
    np.testing.assert_allclose(fc.tick(HOVER, 4.0)[:4], np.mean(0.01 * np.arange(150, 200)))
    with pytest.raises(ValueError, match="average_s"):
        fc.frozen(1.5)
    s = fc.sample()
    assert s["mode"] == "frozen"


def test_sample_wraps_the_yaw_setpoint():
    fc = FlightController()
    fc.closed_loop({"yaw_rad": math.radians(190.0), "height_m": 4.0}, t=0.0)
    fc.tick(HOVER, 0.0)
    assert fc.sample()["yaw_d_deg"] == pytest.approx(-170.0)
