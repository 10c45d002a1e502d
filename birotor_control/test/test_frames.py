"""frames.py: the one REP 103 <-> paper conversion (docs/conventions.md)."""

import math

import numpy as np
import pytest

from birotor_control.frames import (
    RX_PI,
    euler_rate_matrix,
    euler_rate_matrix_inverse,
    euler_zyx_from_rotation,
    paper_reference_from_rep103,
    paper_state_from_rep103,
    quaternion_wxyz_from_rotation,
    rep103_from_paper_state,
    rotation_from_quaternion_wxyz,
    rotation_paper_from_odom,
    rotation_zyx,
    vector_paper_to_rep103,
    vector_rep103_to_paper,
    yaw_odom_from_paper,
    yaw_paper_from_odom,
)

RNG = np.random.default_rng(7)


def _rot(axis: int, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


def _quat_from_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    return quaternion_wxyz_from_rotation(_rot(2, yaw) @ _rot(1, pitch) @ _rot(0, roll))


def _random_rpy() -> tuple[float, float, float]:
    return (RNG.uniform(-1.2, 1.2), RNG.uniform(-1.2, 1.2), RNG.uniform(-3.1, 3.1))


def test_vectors_flip_y_and_z_both_ways():
    v = np.array([1.0, 2.0, 3.0])
    np.testing.assert_array_equal(vector_rep103_to_paper(v), [1.0, -2.0, -3.0])
    np.testing.assert_array_equal(vector_paper_to_rep103(vector_rep103_to_paper(v)), v)


def test_gravity_and_hover_thrust_directions():
    # Gravity: odom -z (down) is paper +z; the thrust of a level vehicle, +z_FLU in odom, is
    # -u R e3 in the paper world (2a).
    np.testing.assert_array_equal(vector_rep103_to_paper([0.0, 0.0, -9.81]), [0, 0, 9.81])
    state = paper_state_from_rep103([0, 0, 1], [0, 0, 0], [1, 0, 0, 0], [0, 0, 0])
    np.testing.assert_allclose(-state.R @ [0, 0, 1], vector_rep103_to_paper([0, 0, 1]))


@pytest.mark.parametrize('trial', range(20))
def test_euler_mapping_and_rotation(trial):
    roll, pitch, yaw = _random_rpy()
    q = _quat_from_rpy(roll, pitch, yaw)
    R_odom = rotation_from_quaternion_wxyz(q)
    state = paper_state_from_rep103(RNG.normal(size=3), RNG.normal(size=3), q, np.zeros(3))
    np.testing.assert_allclose(state.eta, [roll, -pitch, -yaw], atol=1e-12)
    np.testing.assert_allclose(state.R, RX_PI @ R_odom @ RX_PI, atol=1e-12)
    np.testing.assert_allclose(state.R, rotation_zyx(*state.eta), atol=1e-12)
    np.testing.assert_allclose(rotation_paper_from_odom(R_odom), state.R, atol=1e-12)
    assert yaw_paper_from_odom(yaw) == -yaw and yaw_odom_from_paper(-yaw) == yaw


@pytest.mark.parametrize('trial', range(20))
def test_round_trip(trial):
    position, velocity, omega = RNG.normal(size=3), RNG.normal(size=3), RNG.normal(size=3)
    q = _quat_from_rpy(*_random_rpy())
    state = paper_state_from_rep103(position, velocity, q, omega)
    p, v, q_back, w = rep103_from_paper_state(state)
    np.testing.assert_allclose(p, position, atol=1e-12)
    np.testing.assert_allclose(v, velocity, atol=1e-12)
    np.testing.assert_allclose(w, omega, atol=1e-12)
    sign = 1.0 if q[0] * q_back[0] + q[1:] @ q_back[1:] > 0 else -1.0
    np.testing.assert_allclose(sign * q_back, q, atol=1e-12)
    np.testing.assert_allclose(state.p, vector_rep103_to_paper(position))
    np.testing.assert_allclose(state.omega_body, [omega[0], -omega[1], -omega[2]])


@pytest.mark.parametrize('trial', range(10))
def test_omega_equals_q_eta_dot_and_matches_the_motion(trial):
    # omega_body = Q(eta) eta_dot, and eta_dot is the actual rate of the Euler angles when the
    # body turns at omega_body (R_dot = R S(omega)).
    q = _quat_from_rpy(*_random_rpy())
    omega_flu = RNG.normal(size=3)
    state = paper_state_from_rep103(np.zeros(3), np.zeros(3), q, omega_flu)
    np.testing.assert_allclose(euler_rate_matrix(state.eta) @ state.eta_dot, state.omega_body,
                               atol=1e-12)
    np.testing.assert_allclose(euler_rate_matrix_inverse(state.eta)
                               @ euler_rate_matrix(state.eta), np.eye(3), atol=1e-12)
    h = 1e-6
    w = state.omega_body
    S = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    R_h = state.R @ (np.eye(3) + h * S + 0.5 * h * h * S @ S)
    d_eta = euler_zyx_from_rotation(R_h) - state.eta
    d_eta[2] = (d_eta[2] + math.pi) % (2 * math.pi) - math.pi
    np.testing.assert_allclose(d_eta / h, state.eta_dot, rtol=1e-4, atol=1e-5)


def test_yaw_rate_sign():
    # The paper's initial yaw rate +3 rad/s about z_FRD is -3 rad/s about z_FLU.
    state = paper_state_from_rep103(np.zeros(3), np.zeros(3), [1, 0, 0, 0], [0, 0, -3.0])
    assert state.eta_dot[2] == pytest.approx(3.0)


def test_reference_conversion():
    ref = paper_reference_from_rep103([1, 2, 3], [4, 5, 6], [7, 8, 9], [1, 1, 1])
    np.testing.assert_array_equal(ref.p_d, [1, -2, -3])
    np.testing.assert_array_equal(ref.v_d, [4, -5, -6])
    np.testing.assert_array_equal(ref.a_d, [7, -8, -9])
    np.testing.assert_array_equal(ref.j_d, [1, -1, -1])


def test_state_is_read_only():
    state = paper_state_from_rep103(np.zeros(3), np.zeros(3), [1, 0, 0, 0], np.zeros(3))
    with pytest.raises(ValueError):
        state.p[0] = 1.0


@pytest.mark.parametrize('bad', [
    dict(position_m=[math.nan, 0, 0]),
    dict(velocity_mps_odom=[0, math.inf, 0]),
    dict(orientation_wxyz=[math.nan, 0, 0, 0]),
    dict(orientation_wxyz=[0, 0, 0, 0]),
    dict(angular_velocity_flu_rad_s=[0, 0]),
])
def test_bad_input_raises(bad):
    args = dict(position_m=np.zeros(3), velocity_mps_odom=np.zeros(3),
                orientation_wxyz=[1, 0, 0, 0], angular_velocity_flu_rad_s=np.zeros(3))
    args.update(bad)
    with pytest.raises(ValueError):
        paper_state_from_rep103(**args)


def test_cross3_is_np_cross_bit_for_bit():
    """The laws use cross3 for speed; it must not change a single bit of their results."""
    from birotor_control.frames import cross3

    rng = np.random.default_rng(7)
    for _ in range(2000):
        a = rng.normal(size=3) * rng.uniform(0.0, 1e3)
        b = rng.normal(size=3)
        assert np.array_equal(cross3(a, b), np.cross(a, b))
