"""Parameters physics allows to be zero accept zero (V1's "no gravity", no drag or damping, no
added mass); values that leave no meaningful model are refused, naming the key and the reason;
a plant with the zeros flies without a NaN; and the CLI takes `"params": {"g": 0}`."""

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest

from flight.scenario_run import run
from sim import params as P
from sim.params import ParamError, load_params
from telemetry.columns import NUMERIC_COLUMNS
from telemetry.scenario import ScenarioError, parse_scenario

ZERO_ALLOWED = ("g", "nu", "m11", "m22", "m33", "C_d", "eta", "C_A0", "k_omega", "k_Q", "I_t",
                "I_t_transverse", "servo_max", "servo_rate", "gyroscopic", "reaction_torque")
POSITIVE = ("rho", "mass", "volume", "length", "d_max", "x_m", "A_f", "A_p", "tau_thrust",
            "thrust_max", "k_T")


@pytest.mark.parametrize("key", ZERO_ALLOWED)
def test_zero_is_accepted_where_physics_allows_it(key):
    assert getattr(load_params(overrides={key: 0}), key) == 0.0


def test_every_scalar_key_has_exactly_one_rule():
    """Each scalar parameter is positive, non-negative or a 0/1 flag: none is left unchecked."""
    scalars = {f.name for f in dataclasses.fields(P.Params)} - set(P._SHAPES)
    for key in scalars:
        rules = [key in P._POSITIVE, key in P._NON_NEGATIVE, key in P._FLAGS]
        assert sum(rules) == 1, key
    assert set(P._POSITIVE) == set(POSITIVE)
    assert set(P._NON_NEGATIVE) | P._FLAGS == set(ZERO_ALLOWED)


@pytest.mark.parametrize("overrides, message", [
    ({"mass": 0}, "mass: must be positive (the airship's inertial mass"),
    ({"volume": 0}, "volume: must be positive (the hull's volume: without it there is no buoyancy"),
    ({"rho": 0}, "rho: must be positive (the air's density"),
    ({"tau_thrust": 0}, "tau_thrust: must be positive (the thrust lag's time constant: each step's "
                        "exp(-h / tau) divides by it)"),
    ({"k_T": 0}, "k_T: must be positive (the propeller speed sqrt(T / k_T)"),
    ({"thrust_max": 0}, "thrust_max: must be positive (the thrusters' limit"),
    ({"A_p": 0}, "A_p: must be positive (a hull area (to leave out the cross-flow drag, set C_d"),
    ({"g": -9.806}, "g: must not be negative (gravity's magnitude, pointing down"),
    ({"C_d": -0.1}, "C_d: must not be negative (a drag coefficient; 0 is no cross-flow drag)"),
    ({"m22": -1}, "m22: must not be negative (an added mass"),
    ({"k_omega": -1}, "k_omega: must not be negative (a damping coefficient"),
    ({"servo_max": 2.0}, "servo_max: must be at most pi/2"),
    ({"J": [3.4, 0, 9.8]}, "J: must be positive definite (an inertia matrix"),
    ({"J": [[3.4, 1, 0], [0, 9, 0], [0, 0, 9.8]]}, "J: must be symmetric (an inertia matrix)"),
    ({"r_cg": [0, 0, 2.0]}, "r_cg: the inertia about the CG, J - mass (|r_cg|^2 I - r_cg r_cg^T), "
                            "must be positive definite"),
    ({"J": [0.01, 0.01, 0.01]}, "J: the inertia about the CG"),
])
def test_meaningless_values_are_refused_naming_the_key_and_the_reason(overrides, message):
    with pytest.raises(ParamError) as err:
        load_params(overrides=overrides)
    assert str(err.value).startswith(message)


def test_a_scenario_names_the_refused_parameter():
    doc = {"duration_s": 5, "params": {"mass": 0},
           "phases": [{"at_s": 0, "mode": "closed_loop", "setpoints": {"height_m": 2}}]}
    with pytest.raises(ScenarioError) as err:
        parse_scenario(doc)
    assert str(err.value).startswith("params.mass: must be positive (the airship's inertial mass")
    parse_scenario({**doc, "params": {"g": 0, "C_d": 0, "m11": 0, "k_omega": 0}})


def every_mode(params):
    """Hover, a turn at 1 m/s, a wayline (not completed), frozen thrusts, then manual thrusts
    and servos: every mode of the flight runner, 40 s."""
    return {"duration_s": 40, "params": params, "initial": {"height_m": 4.0},
            "phases": [{"at_s": 0, "mode": "closed_loop",
                        "setpoints": {"height_m": 4, "u_mps": 1.0, "yaw_deg": 45}},
                       {"at_s": 10, "mode": "waypoint", "waypoints": [[0, 0, -4], [200, 0, -5]]},
                       {"at_s": 25, "mode": "frozen", "average_s": 5},
                       {"at_s": 30, "mode": "manual", "thrust_n": [2, 1, 2, 1],
                        "servo_deg": [30, -20, 10, 0]}]}


def test_zero_gravity_drag_added_mass_and_damping_fly_without_a_nan():
    """g, C_d, m11 and k_omega at 0 (and the other zero-able coefficients): the log is finite
    wherever the Mk-II's is (the cross-track columns are blank outside waypoint mode), and the
    airship really moved."""
    zeros = {"g": 0, "C_d": 0, "m11": 0, "k_omega": 0}
    more = {**zeros, "m22": 0, "m33": 0, "C_A0": 0, "eta": 0, "k_Q": 0, "I_t": 0, "nu": 0}
    base, _, _ = run(parse_scenario(every_mode({})))
    for params in (zeros, more):
        values, modes, flight = run(parse_scenario(every_mode(params)))
        assert flight.params.g == 0.0 and flight.params.m11 == 0.0
        assert set(modes) == {"closed_loop", "waypoint", "frozen", "manual"}
        finite, expected = np.isfinite(values), np.isfinite(base)
        bad = [NUMERIC_COLUMNS[j] for j in np.nonzero((finite != expected).any(axis=0))[0]]
        assert not bad, f"{params}: not finite where the Mk-II's log is: {bad}"
        assert np.all(np.abs(values[expected]) < 1e6)
        u = values[:, NUMERIC_COLUMNS.index("u_mps")]
        assert np.max(np.abs(u)) > 0.5  # it flew


def simulate(tmp_path, params):
    path = tmp_path / "s.json"
    path.write_text(json.dumps({"duration_s": 5, "params": params,
                                "phases": [{"at_s": 0, "mode": "closed_loop",
                                            "setpoints": {"height_m": 2}}]}))
    return subprocess.run([sys.executable, "-m", "cli.main", "simulate", str(path),
                           "--csv", str(tmp_path / "out.csv")],
                          capture_output=True, text=True, timeout=120)


def test_cli_simulate_takes_zero_gravity(tmp_path):
    proc = simulate(tmp_path, {"g": 0})
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "out.csv").read_text().count("\n") == 5 * 50 + 2  # header and 251 ticks


def test_cli_simulate_refuses_zero_mass_with_one_line(tmp_path):
    proc = simulate(tmp_path, {"mass": 0})
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert "params.mass: must be positive" in lines[0] and "inertial mass" in lines[0]
    assert not (tmp_path / "out.csv").exists()
