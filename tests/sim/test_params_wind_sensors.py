"""Parameter sets, wind and sensor models."""

import math

import numpy as np
import pytest

from sim import hull
from sim.params import ParamError, load_params
from sim.sensors import SONAR_RANGE_M, Sensors
from sim.wind import Wind


def test_presets_carry_the_flight_day_masses_and_volumes():
    day = load_params("flight-2012-04-12")
    assert (day.mass, day.volume) == (6.102, 4.50)
    assert day.heaviness == pytest.approx(0.684, abs=0.002)  # Table 4-1 average
    assert load_params("flight-2012-04-15").heaviness == pytest.approx(0.708, abs=0.002)


def test_overrides_by_key_and_diagonal_inertia():
    p = load_params(overrides={"k_omega": 2.0, "J": [1, 2, 3]})
    assert p.k_omega == 2.0
    assert np.allclose(p.inertia, np.diag([1, 2, 3]))


@pytest.mark.parametrize("overrides, key", [
    ({"k_omegaa": 1}, "k_omegaa"),
    ({"mass": float("nan")}, "mass"),
    ({"mass": -1}, "mass"),
    ({"r_cg": [0, 0]}, "r_cg"),
    ({"thruster_positions": [[0, 0, 0]] * 3}, "thruster_positions"),
    ({"J": [[1, 0, 0], [0, -1, 0], [0, 0, 1]]}, "J"),
    ({"C_d": "big"}, "C_d"),
    ({"gyroscopic": 0.5}, "gyroscopic"),
    ({"k_omega": 1e9}, "k_omega"),  # more than 100 times the Mk-II's: no longer this airship
    ({"mass": 1000.0}, "mass"),
])
def test_bad_overrides_are_rejected_naming_the_key(overrides, key):
    with pytest.raises(ParamError) as err:
        load_params(overrides=overrides)
    assert str(err.value).startswith(f"{key}:")


def test_unknown_preset_is_rejected():
    with pytest.raises(ParamError, match="preset"):
        load_params("mk3")


def test_hull_profile_integrals_match_the_spec_checks():
    tail, nose = hull.profile_ends()
    assert tail == pytest.approx(-2.22, abs=0.01) and nose == pytest.approx(2.42, abs=0.01)
    assert hull.planform_area() == pytest.approx(5.23, abs=0.01)
    assert hull.hull_volume() == pytest.approx(5.16, abs=0.01)
    assert hull.damping_coefficient(1.204, 0.67) == pytest.approx(4.14, abs=0.01)


@pytest.mark.parametrize("from_deg, north, east", [(0, -1, 0), (90, 0, -1), (180, 1, 0), (270, 0, 1)])
def test_wind_direction_is_meteorological(from_deg, north, east):
    wind = Wind(2.0, from_deg)
    wind.block(3)
    assert wind.now()[:, 0] == pytest.approx([2 * north, 2 * east, 0.0], abs=1e-12)


def test_dryden_gusts_have_the_set_intensity_and_are_seeded():
    runs = 200
    wind = Wind(1.0, 0.0, 0.5, n=runs, seed=4)
    blocks = np.concatenate([wind.block(1000).gusts for _ in range(5)])  # 10 s each
    gust = wind.now() - wind.mean  # across the ensemble at one instant: stationary statistics
    assert gust[:2].std(axis=1) == pytest.approx([0.5, 0.5], rel=0.2)
    assert abs(gust[2].std()) < 0.5  # vertical gusts weaker near the ground
    again = Wind(1.0, 0.0, 0.5, n=runs, seed=4)
    assert np.array_equal(np.concatenate([again.block(1000).gusts for _ in range(5)]), blocks)


def test_an_airships_gusts_do_not_depend_on_the_others_or_on_the_blocks():
    """Run i of a Monte Carlo gets the gusts of run i, however many runs fly and however the
    flight is cut into blocks (the scenario's duration, the chunks)."""
    many = Wind([1.0, 0.5, 2.0], [0, 90, 180], [0.3, 0.2, 0.4], n=3, seed=7)
    one = Wind(1.0, 0.0, 0.3, n=1, seed=7)
    a = np.concatenate([many.block(500).gusts[2:] for _ in range(4)])[:, :, 0]
    b = np.concatenate([one.block(n).gusts[2:] for n in (300, 700, 1000)])[:, :, 0]
    assert np.array_equal(a, b) and np.abs(a).max() > 0.05


def test_ideal_sensors_pass_the_truth_through():
    truth = np.arange(12.0)
    assert np.array_equal(Sensors("ideal").measure(0.0, truth), truth)


def test_imu_updates_at_20_hz_and_holds_between():
    sensors = Sensors("dgps", seed=1)
    truth = np.zeros(12)
    rolls = []
    for k in range(50):  # one second at 50 Hz
        truth[6] = math.radians(k)
        rolls.append(sensors.measure(k * 0.02, truth)[6])
    assert len(set(np.round(rolls, 12))) == 20


def test_sonar_height_below_6_m_and_gps_after_five_outliers():
    sensors = Sensors("sgps", seed=2)
    truth = np.zeros(12)
    truth[2] = -3.0
    t, heights = 0.0, []
    for _ in range(50):
        heights.append(-sensors.measure(t, truth)[2])
        t += 0.02
    assert abs(np.mean(heights[5:]) - 3.0) < 0.05  # sonar: centimetre noise
    truth[2] = -(SONAR_RANGE_M + 4.0)
    readings_beyond = []
    for _ in range(100):  # 2 s: 20 sonar readings beyond range
        readings_beyond.append(-sensors.measure(t, truth)[2])
        t += 0.02
    assert readings_beyond[0] == pytest.approx(3.0, abs=0.1)  # held while fewer than 5 outliers
    assert abs(readings_beyond[-1] - (SONAR_RANGE_M + 4.0)) < 5.0  # GPS height: metre-level
    assert abs(readings_beyond[-1] - 3.0) > 2.0
