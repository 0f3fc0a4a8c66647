"""Validation cases flown closed loop (validation-cases.md V2-V10 and the LLC step of sec 3.2.1).

Each test flies its case's scenario(s) through the scenario runner and reads the figure out of
the simulated log with the case's own reading (validation.cases, the same definition
`airship-gs validate` reports); every check of the case must land in its band.
"""

import math

import numpy as np
import pytest

from validation.cases import (
    TABLE_3_2,
    FlightLog,
    distance_from_path,
    munk_moment_eq_4_12,
    run_case,
    step_response,
    turn_overshoots,
)

# Checks this model does not reproduce yet, with the cause found; each stays a strict xfail test
# below (it fails the suite the day it starts to pass, so the entry can go).
KNOWN_DISCREPANCIES = {
    ("V6", "pitch departure within 30 s of freezing"):
        "the assumed CG depth r_cg z = 0.10 m (mk2-parameters.md) gives m g z_cg = 6.3 N m/rad of "
        "pendulum stiffness against the Munk pitch stiffness (m22 - m11) u^2 = 4.0 N m/rad at "
        "1 m/s, so pitch stays stable (0.7 deg; 3.2 deg from sec 4.2.8's second initial "
        "conditions, roll +1 and pitch +4 deg). The sweep in V6's report notes: z_cg 0.05 m "
        "departs 1.1 deg (the hull's cross-flow drag kills w faster than the Munk moment grows) "
        "and already takes the LLC pitch step to 36 % overshoot; 0.02 m departs 12 deg, but the "
        "step overshoots 48 % and settles in 10.8 s, and the open-loop drop falls at 1.85 m/s: "
        "no CG depth reproduces every case",
    ("V7", "dynamic guidance: largest cross-track overshoot at the turns"):
        "3.9 m at the turns (thesis < 3 m) with the Table 3-1 and 4-9 gains: at 1 m/s and the "
        "15 deg/s yaw-rate limit the finless hull side-slips up to 0.7 m/s through the turn, and "
        "its sideslip, damped only by App. B's quadratic cross-flow drag, has not settled 30 s "
        "later: that drag at 0.15 m/s turns the ground track by 0.33 deg/s, so the heading swings "
        "past the course and the 40 m legs end with the nose 6-10 deg off it (V7's report "
        "notes); the turns "
        "entered with the nose outside overshoot most (2.4, 3.5, 3.9 m). Eq 3.13-3.20 are "
        "implemented as printed (the ghost law overshoots 2.7 m, thesis 6 m). The 4 m switch "
        "radius is the one sec 3.3.1.1 gives for both simulations; only a 6 m radius would bring "
        "the largest overshoot to 2.8 m",
}


def assert_checks(case_id: str):
    """Fly a case and assert each of its checks (but the known discrepancies); the failures
    name figure and band."""
    outcome = run_case(case_id)
    assert outcome.checks, f"{case_id} has no checks"
    failures = [c.describe() for c in outcome.checks
                if not c.passed and (case_id, c.name) not in KNOWN_DISCREPANCIES]
    if failures:
        pytest.fail(f"{case_id}: " + "; ".join(failures), pytrace=False)
    return outcome


@pytest.mark.parametrize("case_id, name", [
    pytest.param(case, name, marks=pytest.mark.xfail(strict=True, reason=why), id=f"{case}-{name}")
    for (case, name), why in KNOWN_DISCREPANCIES.items()
])
def test_known_discrepancy_lands_in_its_band(case_id, name):
    check = next(c for c in run_case(case_id).checks if c.name == name)
    assert check.passed, check.describe()


def test_v2_hover_thrust_gives_heaviness_and_cg():
    """V2 (sec 4.2.2): total up-thrust 6.9 +- 0.4 N averaged 10-25 s; eq 4.4 x_cg within 5 mm."""
    outcome = assert_checks("V2")
    log = outcome.logs["hover"]
    assert abs(log.mean("height_m", 10, 25) - 4.0) < 0.1  # it really hovered at 4 m


def test_v3_drop_from_12_m_terminal_rate():
    """V3 (sec 4.2.3): hover at 12 m, thrusters off: 1.75-1.86 m/s +- 0.1 read early in the fall."""
    outcome = assert_checks("V3")
    log = outcome.logs["drop"]
    assert log.mean("height_m", 40, 50) == pytest.approx(12.0, abs=0.2)
    assert np.all(log["thrust1_n"][log.t > 52] < 0.1)  # the thrusters are really off


def test_v4_frozen_z_thrust_yaws_clockwise_at_12_to_14_dps():
    """V4 (sec 4.2.7): hover at 5 m, frozen z-thrust with servos at 0: r > 0 settles at 12-14."""
    outcome = assert_checks("V4")
    log = outcome.logs["frozen"]
    frozen = log.modes == "frozen"
    assert frozen.any()
    assert np.allclose(log["servo1_cmd_deg"][frozen], 0.0)


def test_v5_damping_slope_equals_k_omega():
    """V5 (sec 4.2.5): the M_z against r^2 slope through 0 is k_omega within 10 %."""
    outcome = assert_checks("V5")
    log = outcome.logs["yaw-rate steps"]
    for j, rate in enumerate((40, 60, 80, 120)):  # the yaw-rate loop really tracked each rate
        assert log.mean("r_dps", 20 + 30 * j + 20, 20 + 30 * j + 29) == pytest.approx(rate, rel=0.02)


def test_v6_frozen_at_1_mps_goes_unstable_and_munk_moment_matches_eq_4_12():
    """V6 (sec 4.2.8): unstable in yaw and pitch within 30 s of freezing at 1 m/s; the Munk moment
    computed from the logged u, v, w with eq 4.12 equals the model's term."""
    assert_checks("V6")


def test_v7_guidance_without_wind():
    """V7 (sec 3.3.2.5 case 1): dynamic guidance overshoots the turns by under 3 m; both laws
    complete the Table 3-2 mission."""
    assert_checks("V7")


def test_v8_guidance_in_a_north_wind():
    """V8 (sec 3.3.2.5 case 2): heading about 55 / -55 deg on waylines 1 / 3, cross-track almost
    nullified; the ghost law is pushed off course."""
    outcome = assert_checks("V8")
    dynamic = outcome.logs["dynamic"]
    assert np.allclose(dynamic["wind_n_mps"], -0.83)  # from the north: the air moves south


def test_v9_gyroscopic_moments_change_attitude_negligibly():
    """V9 (sec 2.4 region A): pitch and yaw steps at zero speed with and without gyroscopic
    moments: attitudes differ by under 0.5 deg."""
    outcome = assert_checks("V9")
    a, b = outcome.logs.values()
    assert a.params.gyroscopic == 1.0 and b.params.gyroscopic == 0.0
    assert np.max(np.abs(a["mz_thrust_nm"] - b["mz_thrust_nm"])) > 0.0  # the term is really on


def test_v10_controller_cancels_the_reaction_torque():
    """V10 (sec 2.4 region D): in hover the differential-thrust yaw moment, -0.2 to -0.3 N m,
    cancels k_Q sum(T)."""
    assert_checks("V10")


def test_llc_pitch_step_settles_within_10_s():
    """Sec 3.2.1: a pitch step settles in under 10 s with little overshoot and no steady-state
    error."""
    assert_checks("LLC")


# ----- the readings themselves, on hand-made logs ----------------------------------------------
def test_step_response_reading():
    t = np.arange(0, 30, 0.02)
    y = np.where(t < 5, 0.0, 10.0 * (1 - np.exp(-(t - 5) / 1.0)))  # first order, tau 1 s
    step = step_response(t, y, 5.0, 0.0, 10.0, 25.0)
    assert step.settling_s == pytest.approx(-math.log(0.05), abs=0.03)  # 3 tau into 5 %
    assert step.overshoot == 0.0
    assert abs(step.final_error) < 1e-6
    ringing = np.where(t < 5, 0.0, 10.0 + 3.0 * np.sin(t))  # never settles, overshoots 30 %
    late = step_response(t, ringing, 5.0, 0.0, 10.0, 24.9)
    assert math.isnan(late.settling_s) and late.overshoot == pytest.approx(0.3, abs=1e-3)


def test_distance_from_path_and_turn_overshoot_reading():
    square = [[0, 0, -4], [0, 40, -4], [40, 40, -4]]
    north, east = np.array([0.0, 20.0, 5.0, 42.0]), np.array([10.0, 43.0, 38.0, 40.0])
    assert np.allclose(distance_from_path(north, east, square), [0.0, 3.0, 2.0, 2.0])
    # a log flying wayline 2 (target 2) 10 m past the turn, 2.5 m outside it
    n = 5
    log = FlightLog({"north_m": np.full(n, 10.0), "east_m": np.full(n, 42.5),
                     "wp_index": np.full(n, 2.0), "xtrack_m": np.full(n, 2.5),
                     "t_s": np.arange(n) * 0.02}, ["waypoint"] * n)
    assert turn_overshoots(log, square) == [2.5]
    assert np.isnan(turn_overshoots(log, TABLE_3_2)).tolist() == [False, True, True]


def test_munk_moment_eq_4_12_signs():
    """Nose-up pitch while flying forward (w > 0) gives a nose-up (destabilising) Munk moment."""
    m = munk_moment_eq_4_12(0.646, 4.672, np.array([1.0]), np.array([0.1]), np.array([0.1]))
    assert m[0, 0] == 0.0
    assert m[0, 1] == pytest.approx(4.026 * 0.1)
    assert m[0, 2] == pytest.approx(-4.026 * 0.1)
