"""Validation cases flown closed loop (validation-cases.md V2-V10 and the LLC step of sec 3.2.1).

Each test flies its case's scenario(s) through the scenario runner and reads the figure out of
the simulated log with the case's own reading (validation.cases, the same definition
`airship-gs validate` reports); every check of the case must land in its band.
"""

import math

import numpy as np
import pytest

from control.guidance import GuidanceConfig
from sim.forces import munk_moment
from sim.params import load_params
from validation.cases import (
    TABLE_3_2,
    V6_FREEZE_S,
    FlightLog,
    departure_deg,
    distance_from_path,
    mission_end_time,
    munk_moment_eq_4_12,
    pitch_stability_boundary,
    run_case,
    step_response,
    turn_overshoots,
)


def assert_checks(case_id: str):
    """Fly a case and assert each of its checks; the failures name figure and band."""
    outcome = run_case(case_id)
    assert outcome.checks, f"{case_id} has no checks"
    failures = [c.describe() for c in outcome.checks if not c.passed]
    if failures:
        pytest.fail(f"{case_id}: " + "; ".join(failures), pytrace=False)
    return outcome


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


def test_v6_frozen_at_1_mps_departs_in_yaw_and_the_munk_moment_is_eq_4_12():
    """V6 (sec 4.2.8, validation-cases.md): frozen at 1 m/s, yaw departs at least 30 deg within
    30 s; the logged Munk moment equals (m22 - m11)[0, u w, -u v]; pitch is reported beside the
    static-stability boundary z_cg* = (m22 - m11) u^2 / (m g), not banded."""
    outcome = assert_checks("V6")
    log = outcome.logs["frozen at 1 m/s"]
    p = log.params
    frozen = log.modes == "frozen"
    assert log.t[frozen][0] == pytest.approx(V6_FREEZE_S)
    assert np.interp(V6_FREEZE_S, log.t, log["u_mps"]) == pytest.approx(1.0, abs=0.05)
    # the figures, read again from the log
    yaw = departure_deg(log, "yaw_deg", V6_FREEZE_S, V6_FREEZE_S + 30.0)
    assert yaw >= 30.0
    u, v, w = log["u_mps"], log["v_mps"], log["w_mps"]
    logged = np.array([munk_moment(p.rho * p.volume, p.m11, p.m22, *x) for x in zip(u, v, w)])
    eq_4_12 = munk_moment_eq_4_12(p.m11, p.m22, u, v, w)
    assert np.max(np.abs(logged - eq_4_12)) <= 1e-9
    assert np.max(np.abs(eq_4_12[frozen, 2])) > 0.5  # the moment is really there (1.2 N m)
    # the check tells a wrong moment: m11 and m22 swapped misses it by far more than its band
    assert np.max(np.abs(logged - munk_moment_eq_4_12(p.m22, p.m11, u, v, w))) > 1.0
    # exactly the spec's bands: yaw and the moment; pitch reported beside z_cg*, not banded
    checks = {c.name: c for c in outcome.checks}
    assert set(checks) == {"yaw departure within 30 s of freezing", "logged Munk moment minus eq 4.12"}
    assert checks["yaw departure within 30 s of freezing"].lo == 30.0
    assert checks["yaw departure within 30 s of freezing"].value == pytest.approx(yaw)
    pitch = departure_deg(log, "pitch_deg", V6_FREEZE_S, V6_FREEZE_S + 30.0)
    assert f"pitch (reported) {pitch:.1f} deg" in outcome.simulated
    assert "z_cg* 0.064 m" in outcome.simulated
    assert any("static-stability boundary" in note and "0.064 m at 1 m/s" in note
               for note in outcome.notes)


def test_v6_pitch_stability_boundary_is_0_064_m_at_1_mps():
    """z_cg* = (m22 - m11) u^2 / (m g): 4.026 / (6.416 * 9.806) = 0.0640 m at 1 m/s, and it
    grows with u^2."""
    p = load_params()
    assert pitch_stability_boundary(p, 1.0) == pytest.approx(0.0640, abs=1e-4)
    assert pitch_stability_boundary(p, 2.0) == pytest.approx(4 * pitch_stability_boundary(p, 1.0))
    # at the boundary the pendulum's pitch stiffness equals the Munk moment's
    z = pitch_stability_boundary(p, 1.0)
    assert p.mass * p.g * z == pytest.approx(p.m22 - p.m11)


def test_v7_guidance_without_wind():
    """V7 (sec 3.3.2.5 case 1, validation-cases.md): the dynamic law as printed, Table 4-9's
    gains, the 4 m switch radius: largest distance from the path at the turns under 4 m, printed
    beside the thesis' 3 m; the ghost law's figure reported beside the thesis' 6 m; both complete
    the Table 3-2 mission."""
    outcome = assert_checks("V7")
    dynamic, ghost = outcome.logs["dynamic"], outcome.logs["ghost"]
    # the law as printed: Table 4-9's gains and the 4 m switch radius, nothing overridden
    for log in (dynamic, ghost):
        assert "hlc" not in log.document["phases"][1]
        assert "switch_radius_m" not in log.document["phases"][1]
    assert GuidanceConfig().switch_radius_m == 4.0 and GuidanceConfig().kp_chi == 0.1
    # the figures, read again from the logs
    turns = turn_overshoots(dynamic, TABLE_3_2)
    assert len(turns) == 3 and all(math.isfinite(x) for x in turns)
    assert max(turns) < 4.0
    ghost_turns = turn_overshoots(ghost, TABLE_3_2)
    assert all(math.isfinite(x) for x in ghost_turns)
    for log in (dynamic, ghost):
        assert mission_end_time(log) < 180.0  # completed
    check = next(c for c in outcome.checks if c.name.startswith("dynamic guidance: largest"))
    assert check.hi == 4.0 and check.value == max(turns)
    assert f"dynamic {max(turns):.2f} m (thesis < 3 m)" in outcome.simulated
    assert f"ghost {max(ghost_turns):.2f} m (thesis about 6 m)" in outcome.simulated
    assert not any(c.name.startswith("ghost guidance: largest") for c in outcome.checks)  # reported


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
