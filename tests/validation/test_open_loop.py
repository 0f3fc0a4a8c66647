"""Validation cases V1, V3 and V4 (validation-cases.md) flown open loop in the simulator."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.dynamics import kinetic_energy
from sim.params import load_params
from sim.plant import Airship
from sim.trim import hover_trim, thrust_fields

IDEAL_FLUID = {"C_d": 0.0, "C_A0": 0.0, "k_omega": 0.0, "g": 1e-12}

speeds = st.floats(-1.5, 1.5)
rates = st.floats(-0.6, 0.6)


@settings(max_examples=12, deadline=None)
@given(u=speeds, v=speeds, w=speeds, p=rates, q=rates, r=rates)
def test_v1_ideal_fluid_conserves_kinetic_energy(u, v, w, p, q, r):
    """V1: no drag, damping, thrust, gravity or wind: body + added-mass energy is conserved."""
    params = load_params(overrides=IDEAL_FLUID)
    ship = Airship(params, initial={"height_m": 5000.0, "u_mps": u, "v_mps": v, "w_mps": w,
                                    "p_dps": math.degrees(p), "q_dps": math.degrees(q), "r_dps": math.degrees(r)})
    e0 = kinetic_energy(params, ship.x)
    cmd = np.zeros(8)
    for _ in range(3000):  # 60 s
        ship.advance(cmd, 0.02)
    assert abs(kinetic_energy(params, ship.x) - e0) <= 1e-6 * max(e0, 1e-9)


def descent_rate_log(preset: str, seconds: float = 40.0) -> np.ndarray:
    """Released from rest 300 m up with the thrusters off: downward velocity at 50 Hz."""
    ship = Airship(load_params(preset), initial={"height_m": 300.0})
    vd = []
    for _ in range(int(seconds / 0.02)):
        ship.advance(np.zeros(8), 0.02)
        vd.append(ship.truth()[5])
    return np.array(vd)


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
    params = load_params()
    cmd = hover_trim(params)
    ship = Airship(params, initial={"height_m": 50.0, **thrust_fields(cmd)})
    r = []
    for _ in range(int(90 / 0.02)):
        ship.advance(cmd, 0.02)
        r.append(math.degrees(ship.truth()[11]))
    steady = np.mean(r[-500:])
    assert 12.0 <= steady <= 14.0
    expected = math.degrees(math.sqrt(params.k_Q * cmd[:4].sum() / params.k_omega))
    assert steady == pytest.approx(expected, rel=0.02)
