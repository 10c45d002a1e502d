"""
birotor_law.py: each equation of the paper's Sec. III as implemented, and the traps.

Design model (2): m p_ddot = m g e3 - u R e3; M(eta) eta_ddot + C(eta, eta_dot) eta_dot =
Q^T tau, built here from the paper's definitions of M and C (not from the law's code).
"""

import math

import numpy as np
import pytest

from birotor_control.allocation import wrench_from_squared_speeds
from birotor_control.birotor_law import (
    BirotorController,
    ControlledAxis,
    angle_acceleration_affine,
    planar_backstepping,
    planar_direction,
    thrust_and_angle,
)
from birotor_control.frames import (
    PaperReference,
    euler_rate_matrix,
    hold_reference_paper,
    paper_state_from_euler,
    rotation_zyx,
)
from birotor_control.params import BirotorGains, ModelParams

MODEL = ModelParams()
GAINS = BirotorGains()
G_ACC = MODEL.gravity_mps2
M_KG = MODEL.mass_kg
RNG = np.random.default_rng(11)
E3 = np.array([0.0, 0.0, 1.0])


def _skew(w):
    return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


def design_eta_ddot(eta, eta_dot, tau):
    """(2b) with the paper's M and C; Q_dot by a central difference along eta_dot."""
    I_b = np.diag(MODEL.inertia_kg_m2)
    Q = euler_rate_matrix(eta)
    h = 1e-6
    Q_dot = (euler_rate_matrix(eta + h * eta_dot) - euler_rate_matrix(eta - h * eta_dot)) / (2 * h)
    M = Q.T @ I_b @ Q
    C = Q.T @ _skew(Q @ eta_dot) @ I_b @ Q + Q.T @ I_b @ Q_dot
    return np.linalg.solve(M, Q.T @ tau - C @ eta_dot)


def _random_state(max_angle=0.3, spin=7.0):
    eta = np.array([RNG.uniform(-max_angle, max_angle), RNG.uniform(-max_angle, max_angle),
                    RNG.uniform(-math.pi, math.pi)])
    eta_dot = np.array([RNG.normal(0, 0.5), RNG.normal(0, 0.5), spin + RNG.normal(0, 1.0)])
    return paper_state_from_euler(RNG.normal(size=3), RNG.normal(size=3), eta, eta_dot)


# --------------------------------------------------------------------------- (6), (7)
def _achieved(axis, u, angle, phi, theta, psi):
    """The acceleration (6) produces: g e3 - (u/m) R e3, in the heading frame."""
    eta = (phi, angle, psi) if axis is ControlledAxis.PITCH else (angle, theta, psi)
    a = G_ACC * E3 - (u / M_KG) * rotation_zyx(*eta) @ E3
    c, s = math.cos(psi), math.sin(psi)
    return np.array([c * a[0] + s * a[1], -s * a[0] + c * a[1], a[2] - G_ACC])


def _demand(a, psi):
    c, s = math.cos(psi), math.sin(psi)
    return np.array([c * a[0] + s * a[1], -s * a[0] + c * a[1], a[2] - G_ACC])


@pytest.mark.parametrize('trial', range(25))
def test_thrust_and_pitch_round_trip_is_exact_in_the_controllable_components(trial):
    # a -> (u, theta_d) -> (6) with the measured roll and yaw gives back b1 and b3 exactly
    # (roll-aware thrust); b2 = (u/m) s_phi is whatever the roll makes it.
    a = np.array([RNG.normal(0, 2), RNG.normal(0, 2), RNG.normal(0, 2)])
    phi, psi = RNG.uniform(-0.3, 0.3), RNG.uniform(-math.pi, math.pi)
    u, theta_d = thrust_and_angle(ControlledAxis.PITCH, a, phi, 0.0, psi, M_KG, G_ACC, 1.4,
                                  0.1)
    b = _demand(a, psi)
    got = _achieved(ControlledAxis.PITCH, u, theta_d, phi, 0.0, psi)
    np.testing.assert_allclose(got[[0, 2]], b[[0, 2]], atol=1e-10)
    assert got[1] == pytest.approx((u / M_KG) * math.sin(phi))
    # (7b) with the whole numerator over (a_z - g); atan2 fixes the quadrant (u > 0).
    assert theta_d == pytest.approx(math.atan((a[0] * math.cos(psi) + a[1] * math.sin(psi))
                                              / (a[2] - G_ACC)))


def test_paper_thrust_7a_misses_the_vertical_when_rolled():
    # (7a) u = m |a - g e3| ignores the roll: the vertical component is off by
    # c_phi |b| / sqrt(b1^2 + b3^2); with zero roll and zero b2 both forms agree.
    a, phi, psi = np.array([0.5, -0.3, 0.2]), 0.1, 0.4
    u_aware, th_aware = thrust_and_angle(ControlledAxis.PITCH, a, phi, 0.0, psi, M_KG, G_ACC,
                                         1.4, 0.1)
    u_paper, th_paper = thrust_and_angle(ControlledAxis.PITCH, a, phi, 0.0, psi, M_KG, G_ACC,
                                         1.4, 0.1, roll_aware=False)
    assert th_aware == th_paper
    b = _demand(a, psi)
    b3_paper = _achieved(ControlledAxis.PITCH, u_paper, th_paper, phi, 0.0, psi)[2]
    ratio = math.cos(phi) * np.linalg.norm(b) / math.hypot(b[0], b[2])
    assert b3_paper == pytest.approx(b[2] * ratio)
    assert abs(b3_paper - b[2]) > 1e-3
    b_flat = np.array([0.5, 0.0, 0.2])  # along the heading at psi = 0
    assert thrust_and_angle(ControlledAxis.PITCH, b_flat, 0.0, 0.0, 0.0, M_KG, G_ACC, 1.4, 0.1,
                            roll_aware=False)[0] == pytest.approx(
        thrust_and_angle(ControlledAxis.PITCH, b_flat, 0.0, 0.0, 0.0, M_KG, G_ACC, 1.4, 0.1)[0])


def test_7b_as_printed_brackets_wrongly():
    # Literal (7b): atan(a_x c_psi + a_y s_psi / (a_z - g)) -> 45 deg for a_x = 1 m/s^2 at
    # psi = 0; the derived form gives the -5.8 deg that produces a_x = 1 m/s^2.
    a = np.array([1.0, 0.0, 0.0])
    _, theta_d = thrust_and_angle(ControlledAxis.PITCH, a, 0.0, 0.0, 0.0, M_KG, G_ACC, 1.4, 0.1)
    literal = math.atan(a[0] * 1.0 + a[1] * 0.0 / (a[2] - G_ACC))
    assert literal == pytest.approx(math.pi / 4)
    assert theta_d == pytest.approx(math.atan(-1.0 / G_ACC))
    assert theta_d < 0.0  # nose down (FRD) to accelerate forward


def test_angle_quadrant_and_limits():
    # A demand below free fall (a_z > g) cannot be produced with u > 0: b3 is clamped and the
    # angle stays in (-pi/2, pi/2); the tilt is clamped at max_tilt_rad.
    u, th = thrust_and_angle(ControlledAxis.PITCH, np.array([0.2, 0.0, 15.0]), 0.0, 0.0, 0.0,
                             M_KG, G_ACC, 0.6, 1.962)
    assert u > 0.0 and abs(th) < math.pi / 2
    assert _achieved(ControlledAxis.PITCH, u, th, 0.0, 0.0, 0.0)[2] == pytest.approx(-1.962)
    u, th = thrust_and_angle(ControlledAxis.PITCH, np.array([30.0, 0.0, 0.0]), 0.0, 0.0, 0.0,
                             M_KG, G_ACC, 0.6, 1.962)
    assert th == pytest.approx(-0.6)
    assert _achieved(ControlledAxis.PITCH, u, th, 0.0, 0.0, 0.0)[2] == pytest.approx(-G_ACC)


@pytest.mark.parametrize('trial', range(25))
def test_thrust_and_roll_round_trip(trial):
    # Remark 1 (mu = a): phi_d = atan2(b2, -b3 / c_theta), u = m sqrt(b2^2 + (b3 / c_theta)^2)
    # give b2 and b3 exactly with the measured pitch; the printed asin(m b2 / u) agrees.
    a = np.array([RNG.normal(0, 2), RNG.normal(0, 2), RNG.normal(0, 2)])
    theta, psi = RNG.uniform(-0.3, 0.3), RNG.uniform(-math.pi, math.pi)
    u, phi_d = thrust_and_angle(ControlledAxis.ROLL, a, 0.0, theta, psi, M_KG, G_ACC, 1.4, 0.1)
    b = _demand(a, psi)
    got = _achieved(ControlledAxis.ROLL, u, phi_d, 0.0, theta, psi)
    np.testing.assert_allclose(got[[1, 2]], b[[1, 2]], atol=1e-10)
    printed = math.asin(M_KG * (a[1] * math.cos(psi) - a[0] * math.sin(psi)) / u)
    assert phi_d == pytest.approx(printed)


# --------------------------------------------------------------------- (11)-(16)
def _alpha_16(e, e_dot, psi, k_v, k_b):
    """(16) exactly as printed."""
    c, s = math.cos(psi), math.sin(psi)
    return ((e_dot[0] * (k_v + k_b) + e[0]) * c + (e_dot[1] * (k_v + k_b) + e[1]) * s
            + k_v * k_b * math.hypot(*e) * math.cos(math.atan2(e[1], e[0]) - psi))


def _alpha_13_printed(e, e_dot, G, k_v, k_b):
    """(13) as printed: dxi/de G G^T e_dot - dV/de G - k_b (G^T e_dot - xi)."""
    xi = k_v * G @ e
    return k_v * G @ (np.outer(G, G) @ e_dot) - e @ G - k_b * (G @ e_dot - xi)


@pytest.mark.parametrize('trial', range(20))
def test_derived_alpha_is_16_and_printed_13_is_not(trial):
    e, e_dot, psi = RNG.normal(size=2), RNG.normal(size=2), RNG.uniform(-math.pi, math.pi)
    G, G_dot = planar_direction(ControlledAxis.PITCH, psi, 7.0)
    law = planar_backstepping(e, e_dot, G, G_dot, GAINS.k_v, GAINS.k_b)
    assert law.alpha == pytest.approx(_alpha_16(e, e_dot, psi, GAINS.k_v, GAINS.k_b))
    assert law.xi == pytest.approx(GAINS.k_v * math.hypot(*e)
                                   * math.cos(math.atan2(e[1], e[0]) - psi))  # (14)
    assert abs(_alpha_13_printed(e, e_dot, G, GAINS.k_v, GAINS.k_b) - law.alpha) > 1e-6


def _composite_v_dot(e, v, G, alpha, k_v):
    """V_c = |e|^2/2 + (v - xi)^2/2 on e_dot = -G v, v_dot = alpha, G frozen."""
    e_dot = -G * v
    z = v - k_v * G @ e
    return e @ e_dot + z * (alpha - k_v * G @ e_dot)


@pytest.mark.parametrize('trial', range(50))
def test_composite_lyapunov_derivative_is_non_positive_with_g_frozen(trial):
    e, v, psi = RNG.normal(size=2), RNG.normal(), RNG.uniform(-math.pi, math.pi)
    G, _ = planar_direction(ControlledAxis.PITCH, psi, 0.0)
    law = planar_backstepping(e, -G * v, G, np.zeros(2), GAINS.k_v, GAINS.k_b)
    assert law.v == pytest.approx(v)
    v_dot = _composite_v_dot(e, v, G, law.alpha, GAINS.k_v)
    assert v_dot == pytest.approx(-law.W - GAINS.k_b * law.z**2)
    assert v_dot <= 1e-12
    assert law.W == pytest.approx(GAINS.k_v * (e @ G) ** 2)  # Fig. 4(h) is -W


def test_printed_13_breaks_the_lyapunov_decrease():
    worst = -math.inf
    for _ in range(200):
        e, v, psi = RNG.normal(size=2), RNG.normal(), RNG.uniform(-math.pi, math.pi)
        G, _ = planar_direction(ControlledAxis.PITCH, psi, 0.0)
        alpha = _alpha_13_printed(e, -G * v, G, GAINS.k_v, GAINS.k_b)
        worst = max(worst, _composite_v_dot(e, v, G, alpha, GAINS.k_v))
    assert worst > 0.1


@pytest.mark.parametrize('exact', [False, True])
def test_lyapunov_derivative_along_the_spinning_design_model(exact):
    # (11) with psi = psi0 + r t: dV_c/dt (by finite differences along the flow) is
    # -W - k_b z^2 - k_v z G_dot^T e, the last term being what (16) neglects; with the exact
    # xi derivative it is -W - k_b z^2.
    r, k_v, k_b = 7.0, GAINS.k_v, GAINS.k_b

    def flow(t, x):
        G, G_dot = planar_direction(ControlledAxis.PITCH, 0.3 + r * t, r)
        e, v = x[:2], x[2]
        law = planar_backstepping(e, -G * v, G, G_dot, k_v, k_b, exact)
        return np.array([*(-G * v), law.alpha])

    def v_c(t, x):
        G, _ = planar_direction(ControlledAxis.PITCH, 0.3 + r * t, r)
        return 0.5 * x[:2] @ x[:2] + 0.5 * (x[2] - k_v * G @ x[:2]) ** 2

    x, t, h = np.array([0.4, -0.2, 0.1]), 0.0, 1e-4
    for _ in range(3000):
        k1 = flow(t, x)
        k2 = flow(t + h / 2, x + h / 2 * k1)
        k3 = flow(t + h / 2, x + h / 2 * k2)
        k4 = flow(t + h, x + h * k3)
        x_next = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if _ % 500 == 250:
            G, G_dot = planar_direction(ControlledAxis.PITCH, 0.3 + r * t, r)
            law = planar_backstepping(x[:2], -G * x[2], G, G_dot, k_v, k_b, exact)
            expected = -law.W - k_b * law.z**2
            if not exact:
                expected -= k_v * law.z * (G_dot @ x[:2])
            x_prev = x - h * k1  # one-step central difference
            numeric = (v_c(t + h, x_next) - v_c(t - h, x_prev)) / (2 * h)
            assert numeric == pytest.approx(expected, rel=1e-3, abs=1e-6)
        x, t = x_next, t + h


# ------------------------------------------------------------------------ (17)-(19)
def test_17_coefficient_and_yaw_term():
    # A = c_phi / I_y and 1/A is (17)'s I_y c_phi + I_y s_phi^2 / c_phi; the tau_psi part of
    # -B/A is chi's I_y s_phi tau_psi / (I_z c_phi).
    I_x, I_y, I_z = MODEL.inertia_kg_m2
    state = _random_state()
    phi = state.eta[0]
    A, B0 = angle_acceleration_affine(ControlledAxis.PITCH, MODEL.inertia_kg_m2, state.eta,
                                      state.eta_dot, state.omega_body, 0.0)
    _, B1 = angle_acceleration_affine(ControlledAxis.PITCH, MODEL.inertia_kg_m2, state.eta,
                                      state.eta_dot, state.omega_body, 0.5)
    assert A == pytest.approx(math.cos(phi) / I_y)
    assert 1.0 / A == pytest.approx(I_y * math.cos(phi) + I_y * math.sin(phi) ** 2
                                    / math.cos(phi))
    assert -(B1 - B0) / A == pytest.approx(I_y * math.sin(phi) * 0.5 / (I_z * math.cos(phi)))


@pytest.mark.parametrize('axis', [ControlledAxis.PITCH, ControlledAxis.ROLL])
@pytest.mark.parametrize('trial', range(10))
def test_feedback_linearisation_gives_angle_ddot_equal_tau_bar_on_2b(axis, trial):
    state = _random_state()
    tau_psi = (1.0 if axis is ControlledAxis.PITCH else -1.0) * 0.5
    tau_bar = RNG.normal(0, 20)
    A, B = angle_acceleration_affine(axis, MODEL.inertia_kg_m2, state.eta, state.eta_dot,
                                     state.omega_body, tau_psi)
    tau_k = (tau_bar - B) / A
    tau = np.array([0.0, tau_k, tau_psi]) if axis is ControlledAxis.PITCH else \
        np.array([tau_k, 0.0, tau_psi])
    k = 1 if axis is ControlledAxis.PITCH else 0
    assert design_eta_ddot(state.eta, state.eta_dot, tau)[k] == pytest.approx(tau_bar,
                                                                              abs=1e-6)


@pytest.mark.parametrize('failed_motor', [1, 2, 3, 4])
def test_pid_19_on_the_error_gives_the_error_dynamics(failed_motor):
    # With the law's torque on (2b): e_ddot + k_d e_dot + k_p e = 0 (integral off), e from the
    # filtered desired angle and its filtered derivatives.
    gains = BirotorGains(k_itheta=0.0)
    ctrl = BirotorController(MODEL, gains, failed_motor)
    k = 1 if failed_motor in (2, 4) else 0
    for _ in range(5):
        state = _random_state(0.2)
        ref = PaperReference(p_d=state.p + RNG.normal(0, 0.05, 3), v_d=RNG.normal(0, 0.1, 3),
                             a_d=np.zeros(3), j_d=np.zeros(3))
        out = ctrl.update(state, ref)
        sign = 1.0 if k == 1 else -1.0
        tau_psi = sign * MODEL.drag_torque_coefficient * out.thrust_n / MODEL.thrust_coefficient
        tau = np.zeros(3)
        tau[k], tau[2] = out.tau_controlled_n_m, tau_psi
        angle_ddot = design_eta_ddot(state.eta, state.eta_dot, tau)[k]
        e_ddot = out.desired_angle_accel_rad_s2 - angle_ddot
        assert e_ddot + gains.k_dtheta * out.angle_rate_error_rad_s \
            + gains.k_ptheta * out.angle_error_rad == pytest.approx(0.0, abs=1e-6)


def test_printed_19_is_negative_damping():
    # theta_ddot = theta_d_ddot + k_d theta_dot + k_p e_theta (as printed) has the closed loop
    # s^2 - k_d s + k_p: unstable. On the error it is s^2 + k_d s + k_p (omega_n 8, zeta 1.1).
    kp, kd = GAINS.k_ptheta, GAINS.k_dtheta
    assert max(np.roots([1.0, -kd, kp]).real) > 0
    assert max(np.roots([1.0, kd, kp]).real) < 0
    # With the integral (19 + int) the cubic s^3 + k_d s^2 + k_p s + k_i is Hurwitz too.
    assert max(np.roots([1.0, kd, kp, GAINS.k_itheta]).real) < 0


# ---------------------------------------------------------------- the controller itself
@pytest.mark.parametrize('failed_motor,off,on', [(2, (2, 4), (1, 3)), (4, (2, 4), (1, 3)),
                                                 (1, (1, 3), (2, 4)), (3, (1, 3), (2, 4))])
def test_hover_equilibrium_and_motors_off(failed_motor, off, on):
    spin = 7.0 if failed_motor in (2, 4) else -7.0
    state = paper_state_from_euler([0.3, -0.2, -1.0], np.zeros(3), [0.0, 0.0, 0.7],
                                   [0.0, 0.0, spin])
    ctrl = BirotorController(MODEL, GAINS, failed_motor)
    out = ctrl.update(state, hold_reference_paper(state.p))
    assert out.motors_off == off
    assert out.controlled_axis is (ControlledAxis.PITCH if failed_motor in (2, 4)
                                   else ControlledAxis.ROLL)
    w_hover = math.sqrt(M_KG * G_ACC / (2 * MODEL.thrust_coefficient))
    for m in off:
        assert out.rotor_speeds_rad_s[m - 1] == 0.0
    for m in on:
        assert out.rotor_speeds_rad_s[m - 1] == pytest.approx(w_hover)
    assert out.thrust_n == pytest.approx(M_KG * G_ACC)
    assert out.tau_controlled_n_m == pytest.approx(0.0, abs=1e-12)
    assert out.lyapunov_derivative == 0.0 and out.saturated == (False,) * 4


@pytest.mark.parametrize('failed_motor', [1, 2])
def test_wrench_of_the_command(failed_motor):
    # The commanded speeds give u, the controlled torque, zero torque on the off axis and
    # the slaved yaw torque (5) (sign: +c u / rho for the 1-3 pair, -c u / rho for 2-4).
    spin = 7.0 if failed_motor == 2 else -7.0
    state = paper_state_from_euler([0.1, 0.2, -1.0], [0.05, -0.02, 0.01], [0.05, -0.03, 1.0],
                                   [0.3, -0.2, spin])
    ref = PaperReference(p_d=state.p + [0.02, -0.01, 0.01], v_d=np.zeros(3), a_d=np.zeros(3),
                         j_d=np.zeros(3))
    out = BirotorController(MODEL, GAINS, failed_motor).update(state, ref)
    assert not any(out.saturated)
    wrench = wrench_from_squared_speeds(MODEL, np.asarray(out.rotor_speeds_rad_s) ** 2)
    k = 2 if failed_motor == 2 else 1
    assert wrench[0] == pytest.approx(out.thrust_n)
    assert wrench[k] == pytest.approx(out.tau_controlled_n_m)
    assert wrench[3 - k] == pytest.approx(0.0, abs=1e-12)
    sign = 1.0 if failed_motor == 2 else -1.0
    assert wrench[3] == pytest.approx(sign * MODEL.drag_torque_coefficient * out.thrust_n
                                      / MODEL.thrust_coefficient)


def test_tracking_feeds_the_reference_acceleration_forward():
    # On the reference with zero errors, the desired pitch is the one that makes the reference
    # acceleration's heading component: b1 = a_d . G.
    psi = 0.5
    state = paper_state_from_euler(np.zeros(3), [0.1, 0.2, 0.0], [0.0, 0.0, psi],
                                   [0.0, 0.0, 7.0])
    a_d = np.array([0.3, -0.1, 0.05])
    ref = PaperReference(p_d=np.zeros(3), v_d=[0.1, 0.2, 0.0], a_d=a_d, j_d=np.zeros(3))
    out = BirotorController(MODEL, GAINS, 2).update(state, ref)
    G = np.array([math.cos(psi), math.sin(psi)])
    assert out.alpha_mps2 == 0.0
    assert out.desired_angle_rad == pytest.approx(math.atan2(-(a_d[:2] @ G), G_ACC - a_d[2]))
    assert out.thrust_n == pytest.approx(M_KG * math.hypot(a_d[:2] @ G, a_d[2] - G_ACC))


def test_switch_from_a_tilted_state_does_not_kick_and_reset_rearms():
    state = paper_state_from_euler([1.0, -1.0, -1.0], [0.2, 0.0, -0.1], [0.07, -0.07, 0.3],
                                   [0.5, -0.4, 0.0])
    ref = hold_reference_paper([0.9, -1.0, -1.0])
    ctrl = BirotorController(MODEL, GAINS, 2)
    first = ctrl.update(state, ref)
    assert first.desired_angle_rate_rad_s == 0.0 and first.desired_angle_accel_rad_s2 == 0.0
    assert np.all(np.isfinite(first.rotor_speeds_rad_s))
    for _ in range(20):
        ctrl.update(state, ref)
    ctrl.reset()
    again = ctrl.update(state, ref)
    np.testing.assert_array_equal(again.rotor_speeds_rad_s, first.rotor_speeds_rad_s)
    assert again.desired_angle_rad == first.desired_angle_rad


def test_saturation_is_flagged_per_motor():
    state = paper_state_from_euler(np.zeros(3), np.zeros(3), np.zeros(3), [0.0, 0.0, 7.0])
    out = BirotorController(MODEL, GAINS, 2).update(state, hold_reference_paper([0, 0, -3.0]))
    assert out.saturated[0] or out.saturated[2]
    assert not out.saturated[1] and not out.saturated[3]
    assert max(out.rotor_speeds_rad_s) == MODEL.max_rotor_speed_rad_s


@pytest.mark.parametrize('bad', [0, 5, -1, True, 2.5])
def test_failed_motor_must_be_1_to_4(bad):
    with pytest.raises(ValueError, match='failed_motor'):
        BirotorController(MODEL, GAINS, bad)


def test_non_finite_input_raises():
    ctrl = BirotorController(MODEL, GAINS, 2)
    good = paper_state_from_euler(np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))
    bad = paper_state_from_euler([math.nan, 0, 0], np.zeros(3), np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match='state'):
        ctrl.update(bad, hold_reference_paper(np.zeros(3)))
    with pytest.raises(ValueError, match='reference'):
        ctrl.update(good, hold_reference_paper([0, math.inf, 0]))
    flipped = paper_state_from_euler(np.zeros(3), np.zeros(3), [1.56, 0.0, 0.0], np.zeros(3))
    with pytest.raises(ValueError, match='configuration space'):
        ctrl.update(flipped, hold_reference_paper(np.zeros(3)))
