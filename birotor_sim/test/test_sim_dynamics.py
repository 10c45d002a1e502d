"""Equations of motion: (3)/(4) in FRD, the gyroscopic term, the derivative, RK4 order."""

import numpy as np
import pytest

from birotor_node_kit.jit import JIT_ENABLED
from birotor_node_kit.shared_parameters import GyroscopicModel
from birotor_sim import dynamics
from birotor_sim.dynamics import (
    mixer_matrix,
    rotor_momentum_flu,
    rotor_wrench,
    state_derivative,
)
from birotor_sim.rotations import quat_from_euler_rpy, quat_to_rotation_matrix
from birotor_sim.simulator import InitialState, SimConfig, Simulator
from birotor_sim.vehicle import VehicleParams

V = VehicleParams()
L, RHO, C = V.arm_length_m, V.thrust_coefficient, V.drag_torque_coefficient
IX, IY, IZ = V.inertia_kg_m2
IP = V.rotor_inertia_kg_m2
ONES = np.ones(4)


def frd(torque_flu):
    """(tau_phi, tau_theta, tau_psi) of a FLU torque: (x, y, z) -> (x, -y, -z), conventions.md."""
    return torque_flu[0], -torque_flu[1], -torque_flu[2]


def test_quadrotor_wrench_reproduces_3a_to_3d():
    rng = np.random.default_rng(1)
    for _ in range(20):
        w = rng.uniform(0.0, 630.0, 4)
        w1, w2, w3, w4 = w ** 2
        u, tau = rotor_wrench(w, ONES, V)
        tau_phi, tau_theta, tau_psi = frd(tau)
        assert u == pytest.approx(RHO * (w1 + w2 + w3 + w4), rel=1e-14)  # (3a)
        assert tau_phi == pytest.approx(L * RHO * (w2 - w4), rel=1e-12, abs=1e-15)  # (3b)
        assert tau_theta == pytest.approx(L * RHO * (w3 - w1), rel=1e-12, abs=1e-15)  # (3c)
        assert tau_psi == pytest.approx(C * (w1 - w2 + w3 - w4), rel=1e-12, abs=1e-15)  # (3d)


def test_birotor_wrench_reproduces_4a_to_4d():
    w1, w3 = 560.0, 540.0
    u, tau = rotor_wrench((w1, 0.0, w3, 0.0), ONES, V)
    tau_phi, tau_theta, tau_psi = frd(tau)
    assert u == pytest.approx(RHO * (w1 ** 2 + w3 ** 2))  # (4a)
    assert tau_phi == 0.0  # (4b)
    assert tau_theta == pytest.approx(L * RHO * (w3 ** 2 - w1 ** 2))  # (4c)
    assert tau_psi == pytest.approx(C * (w1 ** 2 + w3 ** 2))  # (4d)
    assert tau_psi == pytest.approx(C * u / RHO)  # (5)


@pytest.mark.parametrize('motor, sign_phi, sign_theta, sign_psi', [
    (1, 0, -1, +1),  # back: nose up is -theta; CCW rotor -> +tau_psi (3d)
    (2, +1, 0, -1),  # left: +tau_phi (3b), CW rotor -> -tau_psi
    (3, 0, +1, +1),  # front: +tau_theta (3c)
    (4, -1, 0, -1),  # right: -tau_phi
])
def test_sign_of_each_motor_torque_in_frd(motor, sign_phi, sign_theta, sign_psi):
    w = np.zeros(4)
    w[motor - 1] = 500.0
    u, tau = rotor_wrench(w, ONES, V)
    assert u == pytest.approx(RHO * 500.0 ** 2)
    got = np.sign(np.round(np.array(frd(tau)), 15))
    assert tuple(got) == (sign_phi, sign_theta, sign_psi)


def test_mixer_comes_from_the_geometry():
    mix = mixer_matrix(V)
    expected = np.array([
        [RHO, RHO, RHO, RHO],
        [0.0, L * RHO, 0.0, -L * RHO],  # tau_x = tau_phi
        [L * RHO, 0.0, -L * RHO, 0.0],  # tau_y = -tau_theta
        [-C, C, -C, C],  # tau_z = -tau_psi
    ])
    np.testing.assert_allclose(mix, expected, rtol=1e-14, atol=1e-20)


def test_effectiveness_scales_thrust_drag_and_momentum():
    w = np.array([500.0, 510.0, 520.0, 530.0])
    e = np.array([1.0, 0.5, 0.0, 0.25])
    u, tau = rotor_wrench(w, e, V)
    u_e, tau_e = rotor_wrench(np.sqrt(e) * w, ONES, V)  # same squared speeds
    assert u == pytest.approx(u_e)
    np.testing.assert_allclose(tau, tau_e, rtol=1e-12)
    h = rotor_momentum_flu(w, e, V, 'consistent')
    assert h[2] == pytest.approx(IP * (500.0 - 0.5 * 510.0 + 0.0 - 0.25 * 530.0))
    h = rotor_momentum_flu(w, e, V, 'paper')
    assert h[2] == pytest.approx(-IP * (500.0 + 0.5 * 510.0 + 0.0 + 0.25 * 530.0))


def flying_state(rpy=(0.0, 0.0, 0.0), rates=(0.0, 0.0, 0.0), speeds=(0.0, 0.0, 0.0, 0.0),
                 velocity=(0.0, 0.0, 0.0)):
    x = np.zeros(17)
    x[2] = 1.0
    x[3:6] = velocity
    x[6:10] = quat_from_euler_rpy(*rpy)
    x[10:13] = rates
    x[13:17] = speeds
    return x


@pytest.mark.parametrize('model, sign', [('paper', -1.0), ('consistent', +1.0)])
def test_gyroscopic_term_direction(model, sign):
    """
    Body rolling at p about +x_FLU, rotors 1 and 3 (both CCW) at equal speed, nothing else.

    By hand, -w x h_r with h_r = (0, 0, hz): -(p, 0, 0) x (0, 0, hz) = (0, p hz, 0).
    consistent: hz = +I_p (w1 + w3): q_dot > 0 (nose down in FLU, -theta_ddot in FRD).
    paper: in FRD, -g_a = -I_p (p, 0, 0) x (0, 0, 1) (w1 + w3) = (0, +I_p p (w1 + w3), 0), a
    positive theta_ddot, which is q_dot < 0 in FLU.
    """
    p, w = 2.0, 500.0
    d = state_derivative(flying_state(rates=(p, 0.0, 0.0), speeds=(w, 0.0, w, 0.0)),
                         (w, 0.0, w, 0.0), ONES, V, model)
    assert d[10] == pytest.approx(0.0, abs=1e-12)
    assert d[11] == pytest.approx(sign * IP * p * 2.0 * w / IY, rel=1e-12)
    # yaw: only the drag torque of (4d), -tau_psi about z_FLU
    assert d[12] == pytest.approx(-C * 2.0 * w ** 2 / IZ, rel=1e-12)
    # a pitching body (q about +y) gets -(0, q, 0) x (0, 0, hz) = (-q hz, 0, 0)
    d = state_derivative(flying_state(rates=(0.0, p, 0.0), speeds=(w, 0.0, w, 0.0)),
                         (w, 0.0, w, 0.0), ONES, V, GyroscopicModel(model))
    assert d[10] == pytest.approx(-sign * IP * p * 2.0 * w / IX, rel=1e-12)


def test_derivative_matches_an_independent_evaluation_of_1():
    rng = np.random.default_rng(7)
    for model in GyroscopicModel:
        for _ in range(10):
            rpy = rng.uniform(-1.0, 1.0, 3)
            rates = rng.uniform(-5.0, 5.0, 3)
            speeds = rng.uniform(0.0, 630.0, 4)
            vel = rng.uniform(-2.0, 2.0, 3)
            eff = rng.uniform(0.0, 1.0, 4)
            x = flying_state(rpy, rates, speeds, vel)
            d = state_derivative(x, speeds, eff, V, model)
            thrust, tau = rotor_wrench(speeds, eff, V)
            h = rotor_momentum_flu(speeds, eff, V, model)
            R = quat_to_rotation_matrix(x[6:10])
            acc = R @ np.array([0.0, 0.0, thrust]) / V.mass_kg - np.array([0, 0, V.gravity_mps2])
            inertia = np.diag(V.inertia_kg_m2)
            w_dot = np.linalg.solve(inertia, tau - np.cross(rates, inertia @ rates)
                                    - np.cross(rates, h) - np.array(V.friction_coefficients)
                                    * rates)
            np.testing.assert_allclose(d[0:3], vel, rtol=1e-14)
            np.testing.assert_allclose(d[3:6], acc, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(d[10:13], w_dot, rtol=1e-10, atol=1e-10)
            # (1c): R_dot = R S(w)
            q = x[6:10]
            eps = 1e-7
            R_dot = (quat_to_rotation_matrix(q + eps * d[6:10])
                     - quat_to_rotation_matrix(q - eps * d[6:10])) / (2 * eps)
            S = np.array([[0, -rates[2], rates[1]], [rates[2], 0, -rates[0]],
                          [-rates[1], rates[0], 0]])
            np.testing.assert_allclose(R_dot, R @ S, atol=1e-6)
            np.testing.assert_array_equal(d[13:17], 0.0)  # no lag: speeds held


def test_motor_lag_derivative_and_rate_limit():
    x = flying_state(speeds=(100.0, 200.0, 300.0, 400.0))
    d = state_derivative(x, (200.0, 200.0, 200.0, 200.0), ONES, V, 'paper', 0.05)
    np.testing.assert_allclose(d[13:17], [2000.0, 0.0, -2000.0, -4000.0])
    d = state_derivative(x, (200.0, 200.0, 200.0, 200.0), ONES, V, 'paper', 0.05, 2500.0)
    np.testing.assert_allclose(d[13:17], [2000.0, 0.0, -2000.0, -2500.0])


def _final_state(dt, model, tau):
    cfg = SimConfig(physics_dt_s=dt, gyroscopic_model=model, motor_time_constant_s=tau,
                    ground_enabled=False)
    initial = InitialState(position_m=(0.0, 0.0, 5.0), velocity_mps=(0.5, -0.2, 0.3),
                           roll_rad=0.2, pitch_rad=-0.1, yaw_rad=0.4,
                           angular_velocity_rad_s=(1.5, -1.0, 3.0),
                           rotor_speeds_rad_s=(480.0, 520.0, 500.0, 470.0))
    sim = Simulator(V, cfg, initial)
    sim.set_rotor_command((505.0, 495.0, 500.0, 498.0))
    sim.advance(1.0)
    t = sim.truth()
    return np.concatenate([t.position_m, t.velocity_mps, t.orientation_wxyz,
                           t.angular_velocity_rad_s, t.rotor_speeds_rad_s])


@pytest.mark.parametrize('model, tau', [('paper', 0.02), ('consistent', 0.0)])
def test_rk4_converges_at_order_4(model, tau):
    """A smooth 1 s tumble (with motor lag in one case): halving dt cuts the error by ~16."""
    x = [_final_state(dt, model, tau) for dt in (0.004, 0.002, 0.001)]
    e_coarse = np.max(np.abs(x[0] - x[1]))
    e_fine = np.max(np.abs(x[1] - x[2]))
    assert e_fine < 1e-5
    assert 14.5 < e_coarse / e_fine < 17.5


@pytest.mark.skipif(not JIT_ENABLED, reason='numba JIT disabled or not installed')
def test_compiled_and_plain_python_integrators_agree():
    """The numba-compiled `integrate` and its Python source give the same tumble and landing."""
    prm, mix, hcoef = dynamics.pack_parameters(V, 'paper', 0.02, 5000.0, True, 0.0)
    x0 = np.zeros(dynamics.STATE_SIZE)
    x0[:17] = flying_state((0.2, -0.1, 0.4), (1.5, -1.0, 3.0), (480.0, 520.0, 500.0, 470.0))
    cmd = np.array([300.0, 320.0, 310.0, 290.0])
    eff = np.array([1.0, 0.5, 1.0, 1.0])
    results = []
    for func in (dynamics.integrate, dynamics.integrate.py_func):
        x, td = x0.copy(), np.zeros(dynamics.N_TOUCHDOWN)
        steps = func(x, 2000, 0.001, cmd, eff, prm, mix, hcoef, td)
        results.append((steps, x, td))
    (s1, x1, td1), (s2, x2, td2) = results
    assert s1 == s2 < 2000 and td1[0] == 1.0  # it landed before the end
    np.testing.assert_allclose(x1, x2, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(td1, td2, rtol=1e-9, atol=1e-12)
