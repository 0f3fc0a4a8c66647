"""Each LLC loop's sign: a positive error gives the corrective moment or force, computed from
the commands through the thruster force formula and the Table 4-3 positions (not through the
controller's own sign tables)."""

import math

import numpy as np
import pytest
from control_testkit import llc_command, meas, setp, wrench

from control.gains import GainSet

DEG = math.radians(1.0)
SUM_RY = 0.994 + 0.977 + 0.977 + 0.994  # sum of |r_y| over the thrusters [m]
SUM_RX = 1.172 + 1.025 + 1.025 + 1.172  # sum of |r_x| [m]
SUM_RX_SIGNED = 2 * 1.172 - 2 * 1.025  # sum of r_x [m]
G = GainSet.preset("retuned")


def delta_wrench(m, s, gains=G):
    """Change of force and moment against the hover command with zero errors."""
    f0, m0 = wrench(llc_command(meas(), setp(), gains))
    f1, m1 = wrench(llc_command(m, s, gains))
    return f1 - f0, m1 - m0


# loop, setpoint offset, expected (axis kind, axis, value per unit of the thesis gain)
CASES = {
    "roll": (setp(roll=DEG), ("moment", 0, SUM_RY)),            # +M_x: right wing down
    "pitch": (setp(pitch=DEG), ("moment", 1, SUM_RX)),          # +M_y: nose up
    "yaw": (setp(yaw=DEG), ("moment", 2, SUM_RY)),              # +M_z: nose right
    "speed": (setp(u=1.0), ("force", 0, 4.0)),                  # +F_x: forward
    "height": (setp(height=5.0), ("force", 2, -4.0)),           # -F_z: up
    "yaw_rate": (setp(yaw_rate=DEG), ("moment", 2, SUM_RY)),    # +M_z
}


@pytest.mark.parametrize("loop", list(CASES))
@pytest.mark.parametrize("preset", ["retuned", "as_in_8"])
def test_positive_error_gives_corrective_wrench_and_nothing_else(loop, preset):
    gains = GainSet.preset(preset)
    s, (kind, axis, per_gain) = CASES[loop]
    df, dm = delta_wrench(meas(), s, gains)
    expected = np.zeros(6)
    expected[(0 if kind == "force" else 3) + axis] = per_gain * gains.gain(loop, "P")
    if loop == "height":  # equal up-thrusts pitch the nose up: the front pair sits further out
        expected[4] = SUM_RX_SIGNED * gains.gain(loop, "P")
    np.testing.assert_allclose(np.concatenate([df, dm]), expected, atol=1e-9)


@pytest.mark.parametrize("loop,m,kind,axis", [
    ("roll", meas(roll=-DEG), "moment", 0),
    ("pitch", meas(pitch=-DEG), "moment", 1),
    ("yaw", meas(yaw=-DEG), "moment", 2),
    ("height", meas(height=3.0), "force", 2),
])
def test_error_from_the_measurement_side_has_the_same_sign(loop, m, kind, axis):
    df, dm = delta_wrench(m, setp())
    value = (df if kind == "force" else dm)[axis]
    assert (value < 0) if loop == "height" else (value > 0)


@pytest.mark.parametrize("loop,m,kind,axis,per_gain", [
    ("roll", meas(p=math.radians(5)), "moment", 0, -SUM_RY * 5),
    ("pitch", meas(q=math.radians(5)), "moment", 1, -SUM_RX * 5),
    ("yaw", meas(r=math.radians(5)), "moment", 2, -SUM_RY * 5),
    ("height", meas(vd=-0.5), "force", 2, 4.0 * 0.5),  # climbing: less up-thrust
])
def test_derivative_terms_damp_the_measured_rate(loop, m, kind, axis, per_gain):
    df, dm = delta_wrench(m, setp())
    value = (df if kind == "force" else dm)[axis]
    assert value == pytest.approx(per_gain * G.gain(loop, "D"), rel=1e-9)


def test_yaw_rate_loop_replaces_the_yaw_loop():
    # a yaw error alone gives nothing while the yaw-rate loop is selected (r_d = r = 0)
    _, dm = delta_wrench(meas(), setp(yaw=math.radians(30), yaw_rate=0.0))
    np.testing.assert_allclose(dm, 0.0, atol=1e-12)
    # and the commanded rate sets the moment: 0.05 N/(deg/s) * 40 deg/s per thruster
    _, dm = delta_wrench(meas(), setp(yaw_rate=math.radians(40)))
    assert dm[2] == pytest.approx(0.05 * 40 * SUM_RY, rel=1e-9)
