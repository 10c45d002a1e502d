"""Measured state: noise statistics of paper case B, determinism for a seed, truth untouched."""

import math

import numpy as np
import pytest

from birotor_sim.rotations import quat_multiply, rotation_vector_from_quat
from birotor_sim.simulator import InitialState, MotorFault, NoiseConfig, SimConfig, Simulator
from birotor_sim.vehicle import VehicleParams

V = VehicleParams()
W2 = V.hover_rotor_speed_rad_s(2)
N = 20000
K_SIGMA = 5.0  # tolerance in standard deviations of the estimators


def _conj(q):
    return np.array([q[0], -q[1], -q[2], -q[3]])


def _errors(sim: Simulator, n: int) -> np.ndarray:
    """(n, 12) measurement errors: position, velocity (odom), rotation (body), rates (body)."""
    truth = sim.truth()
    out = np.empty((n, 12))
    for i in range(n):
        m = sim.measure()
        out[i, 0:3] = m.position_m - truth.position_m
        out[i, 3:6] = m.velocity_mps - truth.velocity_mps
        out[i, 6:9] = rotation_vector_from_quat(
            quat_multiply(_conj(truth.orientation_wxyz), m.orientation_wxyz))
        out[i, 9:12] = m.angular_velocity_rad_s - truth.angular_velocity_rad_s
        assert abs(np.linalg.norm(m.orientation_wxyz) - 1.0) < 1e-12
    return out


def test_paper_case_b_variances():
    noise = NoiseConfig.paper_case_b()
    assert (noise.position_variance_m2, noise.velocity_variance_m2_s2,
            noise.orientation_variance_rad2, noise.angular_velocity_variance_rad2_s2) == (
        49e-6, 25e-4, 3e-4, 2.7e-3)


def test_noise_statistics_match_the_configured_variances():
    noise = NoiseConfig.paper_case_b()
    sim = Simulator(V, SimConfig(noise=noise, seed=42), InitialState(
        position_m=(1.0, 2.0, 3.0), velocity_mps=(0.3, -0.2, 0.1), roll_rad=0.2,
        pitch_rad=-0.4, yaw_rad=1.0, angular_velocity_rad_s=(0.5, -0.5, 3.0)))
    sim.advance(0.05)
    truth_before = sim.truth()
    e = _errors(sim, N)
    variances = np.repeat([noise.position_variance_m2, noise.velocity_variance_m2_s2,
                           noise.orientation_variance_rad2,
                           noise.angular_velocity_variance_rad2_s2], 3)
    # (N - 1) s^2 / sigma^2 ~ chi2(N - 1): the std of s^2 is sigma^2 sqrt(2 / (N - 1))
    s2 = e.var(axis=0, ddof=1)
    np.testing.assert_array_less(np.abs(s2 - variances), K_SIGMA * variances * math.sqrt(
        2.0 / (N - 1)))
    np.testing.assert_array_less(np.abs(e.mean(axis=0)), K_SIGMA * np.sqrt(variances / N))
    # white and independent across channels: sample correlations ~ N(0, 1/N)
    corr = np.corrcoef(e.T) - np.eye(12)
    assert np.max(np.abs(corr)) < K_SIGMA / math.sqrt(N)
    # truth is separate: measuring changed nothing
    truth_after = sim.truth()
    np.testing.assert_array_equal(truth_after.position_m, truth_before.position_m)
    np.testing.assert_array_equal(truth_after.orientation_wxyz, truth_before.orientation_wxyz)


def test_zero_noise_measures_the_truth():
    sim = Simulator(V, SimConfig(), InitialState(roll_rad=0.3, velocity_mps=(1.0, 0.0, 0.0)))
    sim.advance(0.1)
    t, m = sim.truth(), sim.measure()
    for name in ('position_m', 'velocity_mps', 'orientation_wxyz', 'angular_velocity_rad_s',
                 'rotor_speeds_rad_s'):
        np.testing.assert_allclose(getattr(m, name), getattr(t, name), rtol=0, atol=1e-15)
    assert m.time_s == t.time_s and m.on_ground == t.on_ground


def _flight(seed: int) -> tuple[np.ndarray, np.ndarray]:
    sim = Simulator(V, SimConfig(noise=NoiseConfig.paper_case_b(), seed=seed),
                    InitialState(rotor_speeds_rad_s=(W2, 0.0, W2, 0.0), roll_rad=0.07))
    sim.add_fault(MotorFault(2, 0.0, 0.0))
    sim.add_fault(MotorFault(4, 0.0, 0.0))
    measured, truth = [], []
    for k in range(100):
        sim.set_rotor_command((W2 + (k % 7), 0.0, W2 - (k % 5), 0.0))
        sim.advance(0.01)
        m, t = sim.measure(), sim.truth()
        measured.append(np.concatenate([m.position_m, m.velocity_mps, m.orientation_wxyz,
                                        m.angular_velocity_rad_s]))
        truth.append(np.concatenate([t.position_m, t.velocity_mps, t.orientation_wxyz,
                                     t.angular_velocity_rad_s, t.rotor_speeds_rad_s]))
    return np.array(measured), np.array(truth)


def test_determinism_for_a_seed():
    m1, t1 = _flight(7)
    m2, t2 = _flight(7)
    np.testing.assert_array_equal(m1, m2)
    np.testing.assert_array_equal(t1, t2)
    m3, t3 = _flight(8)
    assert not np.array_equal(m1, m3)
    np.testing.assert_array_equal(t1, t3)  # noise never feeds back into the truth


@pytest.mark.parametrize('field', ['position_variance_m2', 'orientation_variance_rad2'])
def test_only_the_configured_channel_is_noisy(field):
    sim = Simulator(V, SimConfig(noise=NoiseConfig(**{field: 1e-2}), seed=3))
    e = _errors(sim, 200)
    noisy = slice(0, 3) if field == 'position_variance_m2' else slice(6, 9)
    assert np.all(np.abs(e[:, noisy]).max(axis=0) > 1e-3)
    mask = np.ones(12, dtype=bool)
    mask[noisy] = False
    assert np.max(np.abs(e[:, mask])) < 1e-12
