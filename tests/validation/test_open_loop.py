"""Validation cases V1, V3 and V4 (validation-cases.md) flown open loop in the simulator."""

import math

import pytest
from hypothesis import given, settings, strategies as st

from validation.cases import descent_rate_log, ideal_fluid_energy_drift, open_loop_yaw_rate

speeds = st.floats(-1.5, 1.5)
rates = st.floats(-0.6, 0.6)


@settings(max_examples=12, deadline=None)
@given(u=speeds, v=speeds, w=speeds, p=rates, q=rates, r=rates)
def test_v1_ideal_fluid_conserves_kinetic_energy(u, v, w, p, q, r):
    """V1: no drag, damping, thrust, gravity or wind: body + added-mass energy is conserved."""
    drift = ideal_fluid_energy_drift({"u_mps": u, "v_mps": v, "w_mps": w, "p_dps": math.degrees(p),
                                      "q_dps": math.degrees(q), "r_dps": math.degrees(r)})
    assert drift <= 1e-6


def test_v3_drop_test_terminal_descent_rate():
    """V3 open loop: the broadside fall settles at the Table 4-4 rate (theory 1.79 m/s).

    The CG's forward offset starts a growing pitch oscillation about 5 s into the fall, so the
    rate is read early in the steady fall, 5-8 s after release (about 3.5 lag time constants).
    """
    vd = descent_rate_log("flight-2012-04-12")
    early_steady = vd[int(5 / 0.02):int(8 / 0.02)].mean()
    assert 1.75 - 0.1 <= early_steady <= 1.86 + 0.1
    assert early_steady == pytest.approx(1.79, abs=0.05)


def test_v4_reaction_torque_open_loop_yaw_rate():
    """V4 open loop: hover thrusts trimmed by hand, servos at 0: steady clockwise yaw 12-14 deg/s."""
    steady, expected, _ = open_loop_yaw_rate()
    assert 12.0 <= steady <= 14.0
    assert steady == pytest.approx(expected, rel=0.02)
