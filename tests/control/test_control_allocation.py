"""Allocation of a thruster's (forward, up) demand to thrust and servo angle, eq 3.3-3.4."""

import math

import pytest
from hypothesis import assume, given, settings, strategies as st

from control.allocation import allocate

SQ3 = math.sqrt(3.0)


@pytest.mark.parametrize("forward,up,thrust,alpha_deg,delivered", [
    (0.0, 2.0, 2.0, 0.0, (0.0, 2.0)),              # straight up
    (1.0, 1.0, math.sqrt(2), 45.0, (1.0, 1.0)),    # half way forward
    (-1.0, SQ3, 2.0, -30.0, (-1.0, SQ3)),          # tilted backward
    (1.5, 0.0, 1.5, 90.0, (1.5, 0.0)),             # straight forward
    (3.0, -1.0, 3.0, 90.0, (3.0, 0.0)),            # down demand: forward part only
    (-2.0, -5.0, 2.0, -90.0, (-2.0, 0.0)),         # down and backward: servo at -90 deg
    (0.0, -1.0, 0.0, 90.0, (0.0, 0.0)),            # pure down demand: nothing delivered
    (8.0, 8.0, 10.0, 45.0, (10 / math.sqrt(2), 10 / math.sqrt(2))),  # limited, same direction
    (0.0, 12.0, 10.0, 0.0, (0.0, 10.0)),
])
def test_hand_computed_cases(forward, up, thrust, alpha_deg, delivered):
    t, a, fwd, u = allocate(forward, up, 10.0)
    assert t == pytest.approx(thrust, abs=1e-12)
    assert math.degrees(a) == pytest.approx(alpha_deg, abs=1e-12)
    assert (fwd, u) == pytest.approx(delivered, abs=1e-12)


demand = st.floats(-30.0, 30.0, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(forward=demand, up=demand, thrust_max=st.floats(0.5, 20.0))
def test_thrust_never_points_down_and_stays_in_range(forward, up, thrust_max):
    t, a, fwd, u = allocate(forward, up, thrust_max)
    assert 0.0 <= t <= thrust_max
    assert abs(a) <= math.pi / 2
    body_z = -t * math.cos(a)  # the thruster's body-z force (z down)
    assert body_z <= 1e-12
    assert (fwd, u) == pytest.approx((t * math.sin(a), t * math.cos(a)), abs=1e-9)


@settings(max_examples=300, deadline=None)
@given(forward=demand, up=st.floats(0.0, 30.0))
def test_feasible_demand_is_delivered_exactly(forward, up):
    assume(math.hypot(forward, up) <= 10.0)
    t, a, fwd, u = allocate(forward, up, 10.0)
    assert (fwd, u) == pytest.approx((forward, up), abs=1e-9)
