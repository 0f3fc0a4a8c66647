"""LLC behaviour: yaw wrapping, integrators and anti-windup, derivative filters, bumpless
gain changes and loop switches, hand-over from a previous command."""

import math

import numpy as np
import pytest
from control_testkit import DT, llc_command, meas, setp, wrench
from hypothesis import given, settings, strategies as st

from control.gains import GainSet
from control.kinematics import wrap_angle
from control.layout import (
    CMD_SIZE,
    L_HEIGHT,
    L_PITCH,
    L_SPEED,
    L_YAW,
    L_YAW_RATE,
    P_HOVER_TRIM,
    X_FILT,
    X_ITERM,
)
from control.llc import llc_engage, llc_initial_state, llc_retune, llc_step

G = GainSet.preset()
PARAMS = G.to_params()


def run(m, s, ticks, params=PARAMS, state=None):
    state = llc_initial_state(params) if state is None else state
    cmd = np.zeros(CMD_SIZE)
    for _ in range(ticks):
        llc_step(params, state, m, s, DT, cmd)
    return state, cmd


# ----- yaw wrapping ---------------------------------------------------------------------------

@settings(max_examples=200, deadline=None)
@given(st.floats(-1e4, 1e4, allow_nan=False))
def test_wrap_angle_range_and_identity(a):
    w = wrap_angle(a)
    assert -math.pi < w <= math.pi
    turns = (a - w) / (2 * math.pi)
    assert turns == pytest.approx(round(turns), abs=1e-9)


def test_yaw_error_is_wrapped_across_180_deg():
    across = llc_command(meas(yaw=math.radians(-179)), setp(yaw=math.radians(179)))
    near_zero = llc_command(meas(yaw=math.radians(1)), setp(yaw=math.radians(-1)))
    # 179 - (-179) = 358 deg wraps to -2 deg: the same command as a -2 deg error at 0 deg
    np.testing.assert_allclose(across, near_zero, atol=1e-12)
    assert wrench(across)[1][2] < 0  # turn left, the short way


@pytest.mark.parametrize("turns", [-3, -1, 1, 2, 50])
def test_yaw_setpoint_beyond_180_is_equivalent(turns):
    base = llc_command(meas(yaw=0.3), setp(yaw=0.5))
    shifted = llc_command(meas(yaw=0.3), setp(yaw=0.5 + 2 * math.pi * turns))
    np.testing.assert_allclose(shifted, base, atol=1e-9)


# ----- integrators and anti-windup ------------------------------------------------------------

def test_integrator_integrates_ki_error_dt():
    state, _ = run(meas(), setp(pitch=math.radians(1.0)), 50)  # 1 deg for 1 s
    assert state[X_ITERM + L_PITCH] == pytest.approx(0.03 * 1.0 * 1.0, rel=1e-9)  # 0.03 N/(deg s)
    assert state[X_ITERM + L_HEIGHT] == pytest.approx(PARAMS[P_HOVER_TRIM])


def test_height_integrator_stops_while_thrust_is_saturated():
    state, cmd = run(meas(height=4.0), setp(height=100.0), 500)  # 96 m error: all at 10 N
    np.testing.assert_allclose(cmd[:4], 10.0)
    assert state[X_ITERM + L_HEIGHT] == pytest.approx(PARAMS[P_HOVER_TRIM])  # no wind-up
    # once the error reverses, it integrates down at once
    state, _ = run(meas(height=4.0), setp(height=3.0), 50, state=state)
    assert state[X_ITERM + L_HEIGHT] == pytest.approx(PARAMS[P_HOVER_TRIM] - 0.05, rel=1e-9)


def test_height_integrator_stops_when_the_demand_points_down():
    state, cmd = run(meas(height=20.0), setp(height=4.0), 500)  # up demand 1.73 - 0.7*16 < 0
    np.testing.assert_allclose(cmd[:4], 0.0, atol=1e-12)  # thrusters cannot push down
    assert state[X_ITERM + L_HEIGHT] == pytest.approx(PARAMS[P_HOVER_TRIM])


def test_without_anti_windup_the_integrator_would_run_away():
    # the same 10 s at a small, unsaturated error integrates the full amount
    state, _ = run(meas(height=4.0), setp(height=4.5), 500)
    assert state[X_ITERM + L_HEIGHT] == pytest.approx(PARAMS[P_HOVER_TRIM] + 0.05 * 0.5 * 10, rel=1e-9)


def test_speed_integrator_stops_when_forward_thrust_saturates():
    state, cmd = run(meas(), setp(u=20.0), 200)
    assert np.all(cmd[:4] == pytest.approx(10.0))
    assert state[X_ITERM + L_SPEED] == 0.0


# ----- derivative filters ---------------------------------------------------------------------

@pytest.mark.parametrize("cutoff_hz", [0.2, 1.0, 3.0])
def test_derivative_filter_step_matches_first_order_response(cutoff_hz):
    params = G.updated({"filters": {"height_hz": cutoff_hz}}).to_params()
    state, _ = run(meas(vd=0.0), setp(), 1, params)  # filter starts at the measured h_dot = 0
    cmd = np.zeros(CMD_SIZE)
    for n in range(1, 151):  # climb-rate step to 1 m/s
        llc_step(params, state, meas(vd=-1.0), setp(), DT, cmd)
        expected = 1.0 - math.exp(-2 * math.pi * cutoff_hz * n * DT)
        assert state[X_FILT + L_HEIGHT] == pytest.approx(expected, rel=1e-9, abs=1e-12)


def test_speed_derivative_is_the_filtered_difference_of_u():
    state, _ = run(meas(vn=0.0), setp(), 1)
    cmd = np.zeros(CMD_SIZE)
    for n in range(1, 51):  # u ramps at 0.5 m/s^2
        llc_step(PARAMS, state, meas(vn=0.5 * n * DT), setp(), DT, cmd)
    # a ramp through a first-order lag: 0.5*(1 - exp(-t/tau)) at the velocity cut-off of 1 Hz
    assert state[X_FILT + L_SPEED] == pytest.approx(0.5 * (1 - math.exp(-2 * math.pi * 1.0)), rel=1e-9)


def test_setpoint_step_gives_no_derivative_kick():
    params, state = PARAMS, llc_initial_state(PARAMS)
    before, after = np.zeros(CMD_SIZE), np.zeros(CMD_SIZE)
    llc_step(params, state, meas(), setp(), DT, before)
    llc_step(params, state, meas(), setp(height=4.1), DT, after)
    # only the P term acts: 0.7 N/m * 0.1 m more up-thrust on each thruster (servos at 0)
    np.testing.assert_allclose(after[:4] - before[:4], 0.07, rtol=1e-9)


# ----- bumpless changes -----------------------------------------------------------------------

def flying_state(params):
    """A state with errors and rates in every loop, after 2 s at a constant measurement."""
    m = meas(height=3.7, roll=0.02, pitch=-0.03, yaw=0.4, vn=0.3, vd=0.05, p=0.01, q=-0.02, r=0.03)
    s = setp(height=4.0, pitch=0.02, yaw=0.5, u=0.6)
    state, cmd = run(m, s, 100, params)
    return m, s, state, cmd


def test_gain_change_is_bumpless():
    new = G.updated({"height": {"P": 0.3, "D": 0.6}, "pitch": {"P": 0.1, "D": 0.2},
                     "yaw": {"P": 0.15}, "roll": {"D": 0.1}, "speed": {"P": 1.5, "D": 0.3}})
    new_params = new.to_params()
    m, s, state, cmd = flying_state(PARAMS)
    ref_state = state.copy()
    llc_retune(PARAMS, new_params, state)
    after, ref = np.zeros(CMD_SIZE), np.zeros(CMD_SIZE)
    llc_step(new_params, state, m, s, DT, after)
    llc_step(PARAMS, ref_state, m, s, DT, ref)
    np.testing.assert_allclose(after, ref, atol=1e-6)  # only the one-tick integration differs
    naive = np.zeros(CMD_SIZE)
    llc_step(new_params, flying_state(PARAMS)[2], m, s, DT, naive)
    assert np.max(np.abs(naive[:4] - ref[:4])) > 0.05  # the bump a plain swap would give


def test_switch_to_the_yaw_rate_loop_is_bumpless():
    m = meas(yaw=0.2, r=0.1)
    state, cmd = run(m, setp(yaw=0.5), 50)
    after = np.zeros(CMD_SIZE)
    llc_step(PARAMS, state, m, setp(yaw=0.5, yaw_rate=math.radians(20)), DT, after)
    np.testing.assert_allclose(after, cmd, atol=1e-9)
    assert state[X_ITERM + L_YAW_RATE] != 0.0  # the rate loop's i-term took over
    assert state[X_ITERM + L_YAW] == 0.0


# ----- hand-over from a previous command ------------------------------------------------------

def test_engage_continues_the_previous_command():
    up = np.array([2.1, 1.5, 1.5, 2.1])  # front/rear pattern (pitch) on a mean (height)
    forward = np.full(4, 0.3)  # equal forward part (speed)
    prev = np.concatenate([np.hypot(forward, up), np.arctan2(forward, up)])
    m = meas(height=4.2, pitch=0.05, yaw=1.0, vd=-0.1, q=0.02)
    s = setp(height=4.2, pitch=0.05, yaw=1.0, u=0.1 * math.sin(0.05))  # setpoints = measured
    state = llc_initial_state(PARAMS)
    llc_engage(PARAMS, state, m, s, prev)
    cmd = np.zeros(CMD_SIZE)
    llc_step(PARAMS, state, m, s, DT, cmd)
    np.testing.assert_allclose(cmd, prev, atol=1e-9)


def test_engage_after_zero_thrust_keeps_the_hover_trim():
    state = llc_initial_state(PARAMS)
    llc_engage(PARAMS, state, meas(height=0.0), setp(height=0.0), np.zeros(CMD_SIZE))
    cmd = np.zeros(CMD_SIZE)
    llc_step(PARAMS, state, meas(height=0.0), setp(height=0.0), DT, cmd)
    np.testing.assert_allclose(cmd[:4], 6.91 / 4)
