"""Guidance (sec 3.3): sigma/mu laws, track frame, course angles, setpoint rates and limits,
wayline switching, hover after the last waypoint, the ghost target (eq 3.5-3.7)."""

import math

import numpy as np
import pytest
from control_testkit import DT, meas
from hypothesis import given, settings, strategies as st

from control.guidance import (
    GuidanceConfig,
    checked_waypoints,
    guidance_initial_state,
    guidance_step,
)
from control.guidance_laws import (
    course_angles,
    ghost_setpoints,
    mu,
    mu_slope,
    sigma,
    sigma_slope,
    to_track_frame,
    track_rotation,
    wayline_angles,
)
from control.layout import (
    G_CHI_MAX,
    G_KP_H,
    G_LAW,
    G_SWITCH_RADIUS,
    G_U_D,
    GS_DONE,
    GS_TARGET,
    GS_XT,
    GS_YT,
    GS_ZT,
    LAW_DYNAMIC,
    LAW_GHOST,
    S_HEIGHT,
    S_PITCH,
    S_ROLL,
    S_U,
    S_YAW,
    S_YAW_RATE,
    SETP_SIZE,
)

CHI_MAX, A = math.radians(45), 1.2
ETA_MAX, B = math.radians(20), 0.8
CFG = GuidanceConfig().to_array()
GHOST = GuidanceConfig(law="ghost").to_array()
EAST_LINE = checked_waypoints([[0, 0, -4], [0, 40, -4]])  # wayline 1 of a flat Table 3-2


def step(m, waypoints=EAST_LINE, cfg=CFG, gstate=None, ticks=1):
    gstate = guidance_initial_state() if gstate is None else gstate
    out = np.zeros(SETP_SIZE)
    for _ in range(ticks):
        guidance_step(cfg, gstate, waypoints, m, DT, out)
    return out, gstate


# ----- sigma and mu (eq 3.13, 3.14, 3.18) -----------------------------------------------------

@pytest.mark.parametrize("y", [-20.0, -3.0, -0.5, 0.0, 0.4, 2.0, 15.0])
def test_sigma_and_mu_equal_the_printed_formulas(y):
    e = math.exp(-A / 2 * y)
    assert sigma(y, CHI_MAX, A) == pytest.approx(CHI_MAX * (e - 1) / (e + 1), abs=1e-12)
    assert sigma_slope(y, CHI_MAX, A) == pytest.approx(-A * CHI_MAX * e / (e + 1) ** 2, abs=1e-12)
    e = math.exp(-B / 2 * y)
    assert mu(y, ETA_MAX, B) == pytest.approx(-ETA_MAX * (e - 1) / (e + 1), abs=1e-12)
    assert mu_slope(y, ETA_MAX, B) == pytest.approx(B * ETA_MAX * e / (e + 1) ** 2, abs=1e-12)


def test_sigma_turns_back_toward_the_line_and_saturates():
    assert sigma(0.0, CHI_MAX, A) == 0.0
    assert sigma(2.0, CHI_MAX, A) < 0 < sigma(-2.0, CHI_MAX, A)  # right of the line: go left
    assert sigma(50.0, CHI_MAX, A) == pytest.approx(-CHI_MAX, rel=1e-9)
    assert sigma(3.0, CHI_MAX, A) == pytest.approx(-sigma(-3.0, CHI_MAX, A))
    assert mu(2.0, ETA_MAX, B) > 0 > mu(-2.0, ETA_MAX, B)  # below the line (z down): climb
    assert mu(80.0, ETA_MAX, B) == pytest.approx(ETA_MAX, rel=1e-9)
    # larger a: steeper approach at the same small offset (Fig 3-15)
    assert abs(sigma(1.0, CHI_MAX, 2.0)) > abs(sigma(1.0, CHI_MAX, 0.5))


@settings(max_examples=100, deadline=None)
@given(st.floats(-30, 30))
def test_sigma_slope_is_its_derivative(y):
    h = 1e-6
    numeric = (sigma(y + h, CHI_MAX, A) - sigma(y - h, CHI_MAX, A)) / (2 * h)
    assert sigma_slope(y, CHI_MAX, A) == pytest.approx(numeric, abs=1e-7)
    numeric = (mu(y + h, ETA_MAX, B) - mu(y - h, ETA_MAX, B)) / (2 * h)
    assert mu_slope(y, ETA_MAX, B) == pytest.approx(numeric, abs=1e-7)


# ----- track frame (eq 3.10, 3.11 corrected) and course angles (eq 3.8, 3.9) ------------------

@pytest.mark.parametrize("start,end,point,expected", [
    ((0, 0, 0), (10, 0, 0), (10, 3, 2), (10, 3, 2)),          # north: x along, y right, z down
    ((0, 0, 0), (0, 10, 0), (-2, 5, 0), (5, 2, 0)),           # east: south is to the right
    ((0, 0, 0), (0, -10, 0), (-2, -5, 0), (5, -2, 0)),        # west: south is to the left
    ((0, 0, 0), (10, 0, -10), (10, 0, 0), (10 / math.sqrt(2), 0, 10 / math.sqrt(2))),  # climb
    ((5, 5, -4), (5, 45, -4), (7, 20, -5), (15, -2, -1)),     # offset start: R (r_a - W_prev)
])
def test_track_frame_hand_cases(start, end, point, expected):
    chi_t, eta_t, _ = wayline_angles(*(np.subtract(end, start)))
    got = to_track_frame(*track_rotation(chi_t, eta_t), *(np.subtract(point, start)))
    assert got == pytest.approx(expected, abs=1e-12)


def test_guidance_uses_r_t_equal_R_times_r_a_minus_w_prev():
    wps = checked_waypoints([[5, 5, -4], [5, 45, -4]])
    _, g = step(meas(north=7, east=20, height=5), wps)
    assert (g[GS_XT], g[GS_YT], g[GS_ZT]) == pytest.approx((15, -2, -1), abs=1e-12)
    # eq 3.11 as printed, R r_a - W_prev, would give (20 - 5, -7 - 5, ...) instead


def test_course_angles_and_their_fallback_at_rest():
    assert course_angles(0.0, 1.0, 0.0, 0.3, 0.1, 0.1) == pytest.approx((math.pi / 2, 0.0))
    chi, eta = course_angles(1.0, 0.0, -1.0, 0.3, 0.1, 0.1)
    assert (chi, eta) == pytest.approx((0.0, math.pi / 4))  # climbing at 45 deg
    assert course_angles(0.01, 0.02, 0.0, 0.3, 0.1, 0.1) == (0.3, 0.1)  # yaw and pitch
    assert course_angles(0.0, 0.0, -0.5, 0.3, 0.1, 0.1) == pytest.approx((0.3, math.pi / 2))


# ----- setpoint laws ----------------------------------------------------------------------------

def test_positive_cross_track_turns_back_toward_the_line():
    # flying east along the line but 3 m right of it (south): psi_d must turn left (north)
    right, _ = step(meas(north=-3, east=10, vn=0, ve=1, yaw=math.pi / 2))
    left, _ = step(meas(north=3, east=10, vn=0, ve=1, yaw=math.pi / 2))
    on, _ = step(meas(north=0, east=10, vn=0, ve=1, yaw=math.pi / 2))
    assert right[S_YAW] < math.pi / 2 < left[S_YAW]
    assert on[S_YAW] == pytest.approx(math.pi / 2, abs=1e-12)


def test_yaw_rate_is_limited_to_15_deg_per_s():
    # crossing the line to the right at 2 m/s: eq 3.20 asks for about -36 deg/s
    out, g = step(meas(north=0, east=10, vn=-2, ve=0, yaw=math.pi / 2), ticks=50)
    assert out[S_YAW] == pytest.approx(math.pi / 2 - math.radians(15), rel=1e-9)


def test_below_the_line_pitches_up_within_the_limits():
    out, g = step(meas(north=0, east=10, ve=1, yaw=math.pi / 2, height=2.0), ticks=1)
    assert out[S_PITCH] > 0
    # sinking through the line at 2 m/s: eq 3.23 asks for about 14 deg/s, limited to 5 deg/s
    out, g = step(meas(north=0, east=10, ve=1, vd=2.0, yaw=math.pi / 2, height=4.0), ticks=50)
    assert out[S_PITCH] == pytest.approx(math.radians(5), rel=1e-9)
    out, g = step(meas(north=0, east=10, ve=1, yaw=math.pi / 2, height=0.0), ticks=1000)
    assert out[S_PITCH] == pytest.approx(math.radians(20), rel=1e-9)  # +-20 deg
    out, _ = step(meas(north=0, east=10, ve=1, yaw=math.pi / 2, height=8.0), ticks=1000)
    assert out[S_PITCH] == pytest.approx(-math.radians(20), rel=1e-9)


def test_height_setpoint_follows_the_waylines_height_at_the_along_track_position():
    climb = checked_waypoints([[0, 0, -4], [0, 40, -6]])  # 4 m -> 6 m over 40 m east
    eta = math.atan2(2, 40)

    def line_height(east, down):  # height of the line's point closest to the airship
        along = east * math.cos(eta) - (down + 4.0) * math.sin(eta)
        return 4.0 + along * math.sin(eta)

    # at rest h_d moves toward the line's height at K_P_h (eq 3.26, signs fixed)
    out, _ = step(meas(north=0, east=20, height=3.0, yaw=math.pi / 2), climb)
    assert out[S_HEIGHT] == pytest.approx(3.0 + 0.2 * (line_height(20, -3) - 3.0) * DT, rel=1e-12)
    # moving along at 1 m/s, the line's climb rate is fed forward: h_d leads by rate / K_P_h
    out, _ = step(meas(north=0, east=20, height=5.0, ve=1.0, yaw=math.pi / 2), climb, ticks=4000)
    rate = math.sin(eta) * math.cos(eta) * 1.0
    assert out[S_HEIGHT] == pytest.approx(line_height(20, -5) + rate / 0.2, rel=1e-7)


def test_first_tick_starts_from_the_measured_state():
    out, _ = step(meas(height=3.3, yaw=0.7, pitch=0.05))
    assert out[S_HEIGHT] == pytest.approx(3.3, abs=0.01)
    assert out[S_YAW] == pytest.approx(0.7, abs=math.radians(15) * DT + 1e-12)
    assert out[S_ROLL] == 0.0 and out[S_U] == 1.0 and math.isnan(out[S_YAW_RATE])


@settings(max_examples=60, deadline=None)
@given(n=st.floats(-50, 50), e=st.floats(-50, 50), h=st.floats(0, 12), vn=st.floats(-2, 2),
       ve=st.floats(-2, 2), vd=st.floats(-1, 1), yaw=st.floats(-4, 4), law=st.sampled_from([0, 1]))
def test_setpoint_rates_and_pitch_limit_hold_everywhere(n, e, h, vn, ve, vd, yaw, law):
    cfg = (CFG, GHOST)[law]
    m = meas(north=n, east=e, height=h, vn=vn, ve=ve, vd=vd, yaw=yaw)
    out, g = step(m, cfg=cfg)
    first = out.copy()
    guidance_step(cfg, g, EAST_LINE, m, DT, out)
    assert abs(out[S_YAW] - first[S_YAW]) <= math.radians(15) * DT + 1e-12
    assert abs(out[S_PITCH] - first[S_PITCH]) <= math.radians(5) * DT + 1e-12
    assert abs(out[S_PITCH]) <= math.radians(20) + 1e-12


# ----- wayline switching and hover ------------------------------------------------------------

SQUARE = checked_waypoints([[0, 0, -4], [0, 40, -6], [40, 40, -3], [40, 0, -5], [0, 0, -4]])


def test_switches_within_the_radius_of_the_target():
    _, g = step(meas(north=0, east=36.1, height=6), SQUARE)  # 3.9 m from waypoint 1
    assert g[GS_TARGET] == 2 and g[GS_DONE] == 0
    _, g = step(meas(north=3.0, east=37.0, height=6), SQUARE)  # 4.24 m away, before it
    assert g[GS_TARGET] == 1
    _, g = step(meas(north=0, east=36.1, height=4))  # the end of the only wayline: hover
    assert g[GS_TARGET] == 1 and g[GS_DONE] == 1


def test_switches_once_past_the_target_even_outside_the_radius():
    _, g = step(meas(north=-10.0, east=41.0, height=5), SQUARE)
    assert g[GS_TARGET] == 2


def test_skips_zero_length_waylines():
    wps = checked_waypoints([[0, 0, -4], [0, 0, -4], [0, 40, -4]])
    _, g = step(meas(), wps)
    assert g[GS_TARGET] == 2 and g[GS_DONE] == 0


def test_hover_after_the_last_waypoint():
    out, g = step(meas(north=20, east=10, height=5.5, ve=1.0, yaw=math.pi / 2), SQUARE, ticks=10)
    psi_before = out[S_YAW]
    m = meas(north=1.0, east=1.0, height=4.5, pitch=0.1, yaw=-2.0, vn=-1.0)
    g[GS_TARGET] = 4  # on the last wayline, within 4 m of its end
    out, g = step(m, SQUARE, gstate=g)
    assert g[GS_DONE] == 1 and g[GS_TARGET] == 4
    assert out[S_U] == 0.0 and out[S_YAW] == psi_before  # heading held
    assert math.isnan(g[GS_YT]) and math.isnan(g[GS_ZT])
    out, g = step(m, SQUARE, gstate=g, ticks=2500)  # 50 s later
    assert out[S_HEIGHT] == pytest.approx(4.0, abs=1e-3)  # the last waypoint's height
    assert out[S_PITCH] == 0.0 and out[S_YAW] == psi_before and out[S_U] == 0.0


def test_hover_flies_back_when_blown_off_the_last_waypoint():
    out, g = step(meas(north=1.0, east=1.0, height=4.0, yaw=-2.0), SQUARE)
    g[GS_TARGET] = 4
    out, g = step(meas(north=1.0, east=1.0, height=4.0, yaw=-2.0), SQUARE, gstate=g)
    assert g[GS_DONE] == 1 and out[S_U] == 0.0  # within the switch radius: hold
    blown = meas(north=-10.0, east=0.0, height=4.0, yaw=math.pi)  # 10 m south, facing south
    out, g = step(blown, SQUARE, gstate=g)
    assert out[S_U] == 0.0  # facing away: turn first
    out, g = step(blown, SQUARE, gstate=g, ticks=13 * 50)  # the turn at 15 deg/s takes 12 s
    assert math.cos(out[S_YAW]) == pytest.approx(1.0, abs=1e-6)  # heading north, to the waypoint
    assert out[S_U] == pytest.approx(min(CFG[G_U_D], CFG[G_KP_H] * (10.0 - CFG[G_SWITCH_RADIUS])))


# ----- ghost vehicle (eq 3.5-3.7) ---------------------------------------------------------------

def test_ghost_setpoints_equations():
    psi, theta, h = ghost_setpoints(4.0, 0.0, -4.0, 0.0, 3.0, -3.0, 0.0)
    assert psi == pytest.approx(math.atan2(-3, 4))
    assert theta == pytest.approx(-math.atan(-1.0 / 5.0))  # target above: nose up
    assert h == 4.0
    assert ghost_setpoints(0.0, 0.0, -4.0, 0.0, 0.0, -2.0, 0.42)[0] == 0.42  # straight below


def test_ghost_target_is_lookahead_ahead_of_the_closest_point():
    north = checked_waypoints([[0, 0, -4], [40, 0, -4]])
    psi_expected = math.atan2(-3.0, 4.0)  # closest point (10, 0), target (14, 0), airship (10, 3)
    m = meas(north=10.0, east=3.0, height=3.0, yaw=psi_expected, pitch=math.atan(1.0 / 5.0))
    out, g = step(m, north, cfg=GHOST)
    assert out[S_YAW] == pytest.approx(psi_expected, abs=1e-12)
    assert out[S_PITCH] == pytest.approx(math.atan(1.0 / 5.0), abs=1e-12)
    assert out[S_HEIGHT] == 4.0
    # near the end the target stays at the target waypoint
    m = meas(north=38.0, east=3.0, height=4.0, yaw=math.atan2(-3.0, 2.0))
    out, _ = step(m, north, cfg=GHOST)
    assert out[S_YAW] == pytest.approx(math.atan2(-3.0, 2.0), abs=1e-12)


def test_config_is_validated_in_thesis_units():
    cfg = GuidanceConfig().updated({"u_d_mps": 1.5, "chi_max_deg": 30})
    arr = cfg.to_array()
    assert arr[G_U_D] == 1.5 and arr[G_CHI_MAX] == pytest.approx(math.radians(30))
    assert arr[G_LAW] == LAW_DYNAMIC and GHOST[G_LAW] == LAW_GHOST
    with pytest.raises(ValueError, match="chi_max_deg"):
        GuidanceConfig().updated({"chi_max_deg": 120})
    with pytest.raises(ValueError, match="bogus"):
        GuidanceConfig().updated({"bogus": 1})
    with pytest.raises(ValueError, match="waypoints"):
        checked_waypoints([[0, 0, -4]])
    with pytest.raises(ValueError, match="waypoints"):
        checked_waypoints([[0, 0, -4], [0, math.nan, 0]])


def test_yaw_setpoint_is_continuous_across_180_deg():
    south = checked_waypoints([[0, 0, -4], [-40, 0, -4]])  # chi_t = 180 deg
    yaw = math.radians(175.0)
    m = meas(north=-5.0, east=0.0, vn=math.cos(yaw), ve=math.sin(yaw), yaw=yaw)  # course 175
    out, _ = step(m, south, ticks=300)  # eq 3.20 turns it right at about 1.7 deg/s for 6 s
    assert math.pi < out[S_YAW] < math.pi + math.radians(10)  # past 180 deg, no jump to -180
