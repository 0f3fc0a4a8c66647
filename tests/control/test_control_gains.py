"""Gain presets (Table 3-1), units at the edge, SI inside, and validation of partial updates."""

import math

import pytest

from control.gains import GAIN_UNITS, LOOPS, PRESETS, GainSet
from control.layout import (
    F_HEADING,
    F_HEIGHT,
    L_HEIGHT,
    L_PITCH,
    L_ROLL,
    L_SPEED,
    L_YAW_RATE,
    P_CUTOFF,
    P_GAIN,
    P_HOVER_TRIM,
    P_THRUST_MAX,
    T_D,
    T_I,
    T_P,
)

DEG = 180.0 / math.pi


def si(params, loop, term):
    return params[P_GAIN + 3 * loop + term]


def test_default_preset_is_the_retuned_column():
    g = GainSet.preset()
    assert g == GainSet.preset("retuned")
    assert [g.gain("height", t) for t in "PID"] == [0.7, 0.05, 1.5]
    assert [g.gain("pitch", t) for t in "PID"] == [0.05, 0.03, 0.1]
    assert [g.gain("speed", t) for t in "PID"] == [0.8, 0.5, 1.2]
    assert [g.gain("yaw_rate", t) for t in "PID"] == [0.05, 0.05, 0.0]


def test_as_in_8_preset():
    g = GainSet.preset("as_in_8")
    assert [g.gain("roll", t) for t in "PID"] == [0.05, 0.01, 0.07]
    assert [g.gain("pitch", t) for t in "PID"] == [0.28, 0.0, 0.22]
    assert [g.gain("height", t) for t in "PID"] == [0.37, 0.0, 0.25]


def test_thesis_units_convert_to_si():
    p = GainSet.preset().to_params()
    assert si(p, L_ROLL, T_P) == pytest.approx(0.02 * DEG)     # N/deg -> N/rad
    assert si(p, L_PITCH, T_I) == pytest.approx(0.03 * DEG)    # N/(deg s) -> N/(rad s)
    assert si(p, L_PITCH, T_D) == pytest.approx(0.1 * DEG)     # N/(deg/s) -> N/(rad/s)
    assert si(p, L_YAW_RATE, T_P) == pytest.approx(0.05 * DEG)
    assert si(p, L_HEIGHT, T_P) == 0.7 and si(p, L_SPEED, T_D) == 1.2  # already SI
    assert p[P_CUTOFF + F_HEIGHT] == 1.0 and p[P_CUTOFF + F_HEADING] == 1.0
    assert p[P_THRUST_MAX] == 10.0
    assert p[P_HOVER_TRIM] == pytest.approx(1.7275)


def test_every_loop_has_units():
    assert set(GAIN_UNITS) == set(LOOPS)
    assert GAIN_UNITS["height"] == ("N/m", "N/(m s)", "N/(m/s)")


def test_partial_update_returns_a_new_set_and_lists_changes():
    g = GainSet.preset()
    new = g.updated({"height": {"P": 0.5}, "filters": {"height_hz": 2.0}})
    assert new.gain("height", "P") == 0.5 and g.gain("height", "P") == 0.7
    assert new.gain("height", "D") == 1.5
    assert g.changes(new) == [
        {"loop": "height", "term": "P", "old": 0.7, "new": 0.5},
        {"loop": "filters", "term": "height_hz", "old": 1.0, "new": 2.0},
    ]
    assert new.as_dict()["filters"]["height_hz"] == 2.0
    assert PRESETS["retuned"]["height"]["P"] == 0.7  # presets untouched


@pytest.mark.parametrize("update,field", [
    ({"heigth": {"P": 0.5}}, "heigth"),
    ({"height": {"Q": 0.5}}, "height.Q"),
    ({"height": {"P": -0.1}}, "height.P"),
    ({"height": {"P": 50.0}}, "height.P"),
    ({"roll": {"D": math.nan}}, "roll.D"),
    ({"roll": {"D": math.inf}}, "roll.D"),
    ({"roll": {"I": "0.1"}}, "roll.I"),
    ({"roll": {"I": True}}, "roll.I"),
    ({"roll": 0.1}, "roll"),
    ({"filters": {"height_hz": 0.0}}, "filters.height_hz"),
    ({"filters": {"height_hz": 100.0}}, "filters.height_hz"),
    ({"filters": {"foo_hz": 1.0}}, "filters.foo_hz"),
])
def test_bad_update_is_rejected_naming_the_field(update, field):
    g = GainSet.preset()
    with pytest.raises(ValueError) as err:
        g.updated(update)
    assert str(err.value).startswith(field + ":") or str(err.value).startswith(field + " ")
    assert g == GainSet.preset()


def test_unknown_preset_and_incomplete_set():
    with pytest.raises(ValueError, match="preset"):
        GainSet.preset("peddiraju")
    with pytest.raises(ValueError, match="missing"):
        GainSet({"roll": {"P": 0.1}})


def test_limits_are_checked():
    with pytest.raises(ValueError, match="thrust_max_n"):
        GainSet.preset().to_params(thrust_max_n=0.0)
    with pytest.raises(ValueError, match="hover_trim_n"):
        GainSet.preset().to_params(hover_trim_n=20.0)
