"""Sign and magnitude of each force term of eq 2.10 and of the thruster model."""

import math
import re

import numpy as np
import pytest

from sim import forces, thrusters
from sim.dynamics import apparent_mass_matrix, build_model, kinetic_energy
from sim.frames import body_to_ned_matrix, euler_to_quaternion, quaternion_to_euler, rotation_ned_to_body
from sim.params import load_params
from sim.plant import Airship, initial_state
from sim.trim import hover_trim, thrust_fields

P = load_params()


def test_thrust_at_alpha_zero_pushes_up_and_at_plus_90_forward():
    fx, fy, fz = thrusters.thruster_force(2.0, math.cos(0.0), math.sin(0.0))
    assert (fx, fy, fz) == pytest.approx((0.0, 0.0, -2.0))  # body z is down: -z is up
    a = math.radians(90)
    fx, fy, fz = thrusters.thruster_force(2.0, math.cos(a), math.sin(a))
    assert (fx, fy, fz) == pytest.approx((2.0, 0.0, 0.0), abs=1e-12)


def test_servo_never_turns_thrust_downward():
    alpha = 0.0
    for _ in range(200):
        alpha = thrusters.servo_step(alpha, math.radians(170), P.servo_max, P.servo_rate, 0.01)
    assert alpha == pytest.approx(math.radians(90))
    fz = thrusters.thruster_force(3.0, math.cos(alpha), math.sin(alpha))[2]
    assert fz <= 1e-12


def test_servo_rate_limit_is_287_deg_per_s():
    alpha = thrusters.servo_step(0.0, math.radians(80), P.servo_max, P.servo_rate, 0.1)
    assert math.degrees(alpha) == pytest.approx(28.7)


def test_reaction_torque_yaws_clockwise_seen_from_above():
    q = thrusters.reaction_torque(1.7, 0.0, P.k_Q, P.I_t)
    assert q == pytest.approx(P.k_Q * 1.7)
    mx, my, mz = thrusters.reaction_torque_body(q, 1.0, 0.0)
    assert mz > 0 and mx == 0  # +z moment in a z-down frame: clockwise from above


def test_reaction_torque_inertial_part_from_spin_up():
    omega = thrusters.propeller_speed(1.0, 1.0 / math.sqrt(P.k_T))
    assert omega == pytest.approx(224.0, rel=0.001)  # eq 2.24
    assert thrusters.reaction_torque(1.0, 100.0, P.k_Q, P.I_t) == pytest.approx(P.k_Q + P.I_t * 100.0)


def test_rotational_damping_opposes_rotation():
    _, my, mz = forces.rotational_damping(P.k_omega, 0.3, -0.4)
    assert my < 0 and mz > 0
    assert math.hypot(my, mz) == pytest.approx(P.k_omega * 0.5**2)  # M_D = k_omega w_hat^2, eq 2.14


def test_munk_moment_equals_eq_4_12():
    m_d, u, v, w = P.rho * P.volume, 1.2, -0.3, 0.4
    mx, my, mz = forces.munk_moment(m_d, P.m11, P.m22, u, v, w)
    k = P.m22 - P.m11
    assert (mx, my, mz) == pytest.approx((0.0, k * u * w, -k * u * v))


def test_gravity_minus_buoyancy_is_the_heaviness():
    m_d = P.rho * P.volume
    fx, fy, fz, *_ = forces.gravity_buoyancy(P.mass, m_d, P.g, *P.r_cg, 0.0, 0.0, 1.0)
    assert fz == pytest.approx(P.heaviness * P.g)
    assert P.heaviness == pytest.approx(0.70, abs=0.01)  # sec 4.2.2 measured 0.704 kg


@pytest.mark.parametrize("roll, pitch", [(10, 0), (-10, 0), (0, 10), (0, -30)])
def test_cg_pendulum_restores_roll_and_pitch(roll, pitch):
    """With the CG straight below the CB, a tilt gives a moment back toward level."""
    m_d = P.rho * P.volume
    r = rotation_ned_to_body(math.radians(roll), math.radians(pitch), 0.0)
    down = r @ np.array([0.0, 0.0, 1.0])
    *_, nx, ny, nz = forces.gravity_buoyancy(P.mass, m_d, P.g, 0.0, 0.0, 0.1, *down)
    assert np.sign(nx) == -np.sign(roll) or roll == 0
    assert np.sign(ny) == -np.sign(pitch) or pitch == 0


def test_gyroscopic_moment_matches_eq_2_30_by_hand():
    spin = P.I_t * 224.0 * math.sqrt(2.0)  # I_t omega_prop at T = 2 N
    alpha, alpha_rate, p, q, r = math.radians(30), 1.5, 0.1, -0.2, 0.3
    c, s = math.cos(alpha), math.sin(alpha)
    got = thrusters.gyroscopic_moment(spin, c, s, alpha_rate, p, q, r)
    hand = (spin * q * c - spin * alpha_rate * c, -spin * (p * c + r * s), spin * q * s - spin * alpha_rate * s)
    assert got == pytest.approx(hand)
    # Derivation check: -omega_tot x L with omega_tot = omega + alpha_rate * y_t, y_t = -y_b (eq 2.2).
    omega_tot = np.array([p, q - alpha_rate, r])
    spin_axis = np.array([s, 0.0, -c])
    assert got == pytest.approx(tuple(-np.cross(omega_tot, spin * spin_axis)))


def test_quaternion_matches_eq_2_1():
    rng = np.random.default_rng(3)
    for _ in range(50):
        roll, pitch, yaw = rng.uniform(-3, 3), rng.uniform(-1.5, 1.5), rng.uniform(-3, 3)
        q = euler_to_quaternion(roll, pitch, yaw)
        r_b2n = np.array(body_to_ned_matrix(*q)).reshape(3, 3)
        assert r_b2n.T == pytest.approx(rotation_ned_to_body(roll, pitch, yaw), abs=1e-12)
        back = quaternion_to_euler(*q)
        assert back == pytest.approx((roll, pitch, yaw), abs=1e-9)


def test_apparent_mass_matrix_is_symmetric_positive_definite():
    m = apparent_mass_matrix(P)
    assert m == pytest.approx(m.T)
    assert np.all(np.linalg.eigvalsh(m) > 0)


def test_hover_trim_holds_level_and_still_without_reaction_torque():
    """Thrusts trimmed by the moment balance of eq 4.4 hold the airship in place."""
    params = load_params(overrides={"reaction_torque": 0.0})
    cmd = hover_trim(params)
    ship = Airship(params, initial={"height_m": 10.0, **thrust_fields(cmd)})
    for _ in range(500):
        ship.advance(cmd, 0.02)
    truth = ship.truth()
    assert -truth[2] == pytest.approx(10.0, abs=0.01)
    assert np.abs(np.degrees(truth[6:9])).max() < 0.1


@pytest.mark.parametrize("initial, message", [
    ({"thrust2_n": 11.0}, "initial.thrust2_n: 11 is out of range [0, 10] N (thrust_max)"),
    ({"thrust1_n": -1.0}, "initial.thrust1_n: -1 is out of range [0, 10] N"),
    ({"servo4_deg": 91.0}, "initial.servo4_deg: 91 is out of range +-90 deg (servo_max)"),
])
def test_an_initial_thrust_or_servo_angle_the_thrusters_cannot_give_is_refused(initial, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        initial_state(initial, P)
    assert initial_state({"thrust1_n": 10.0, "servo1_deg": -90.0}, P)[1][[0, 4]] == pytest.approx(
        [10.0, -math.pi / 2])


def test_kinetic_energy_of_state():
    x, _ = initial_state({"u_mps": 1.0}, P)
    assert kinetic_energy(P, x) == pytest.approx(0.5 * (P.mass + P.m11))


def test_model_packs_planform_centroid_aft_of_cb():
    assert -0.05 < build_model(P).scalars[10] < 0.0


def test_resting_on_the_ground_holds_the_airship_level_until_it_lifts_off():
    ship = Airship(P, initial={"height_m": 0.0, "yaw_deg": 30.0, "pitch_deg": 5.0})
    for _ in range(250):  # idle for 5 s: the CG offset would tip it about the CB in the air
        ship.advance(np.zeros(8), 0.02)
    truth = ship.truth()
    assert truth[2] == 0.0 and np.allclose(truth[3:6], 0.0) and np.allclose(truth[9:12], 0.0)
    assert np.degrees(truth[6:9]) == pytest.approx([0.0, 0.0, 30.0], abs=1e-9)
    assert truth[0] == truth[1] == 0.0  # no creep by what each step integrated before the ground
    light = np.array([1.0, 1.0, 1.0, 1.0, 0, 0, 0, 0])  # 4 N: it stays down, the reaction torque
    for _ in range(250):                                  # and a forward tilt of the servos held
        ship.advance(light + np.array([0, 0, 0, 0, 0.3, 0.3, 0.3, 0.3]), 0.02)
    truth = ship.truth()
    assert truth[0] == truth[1] == 0.0 and np.degrees(truth[8]) == pytest.approx(30.0, abs=1e-9)
    lift = np.array([3.0, 3.0, 3.0, 3.0, 0, 0, 0, 0])  # 12 N up against about 6.9 N of heaviness
    for _ in range(100):
        ship.advance(lift, 0.02)
    assert -ship.truth()[2] > 0.2


def test_the_inlined_copies_of_eq_2_1_agree_with_the_named_rotation():
    """The decoder's body velocity and the controller's forward speed write eq 2.1 out in plain
    floats for speed; they must stay `rotation_ned_to_body`."""
    from control.kinematics import body_forward_speed
    from telemetry.mavlink.decoder import body_velocity

    rng = np.random.default_rng(21)
    for _ in range(200):
        roll, pitch, yaw = rng.uniform(-math.pi, math.pi), rng.uniform(-1.5, 1.5), rng.uniform(-math.pi, math.pi)
        v_ned = rng.normal(size=3)
        want = rotation_ned_to_body(roll, pitch, yaw) @ v_ned
        assert body_velocity(roll, pitch, yaw, *v_ned) == pytest.approx(want, abs=1e-12)
        assert body_forward_speed(*v_ned, math.sin(pitch), math.cos(pitch), math.sin(yaw),
                                  math.cos(yaw)) == pytest.approx(want[0], abs=1e-12)
