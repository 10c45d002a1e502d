"""The paper's case studies A, B, C (Lippiello et al. 2014, Sec. IV-B) as references."""

import math

import numpy as np
import pytest

from birotor_planner.cases import (
    CASE_A_STEADY_STATE_S,
    CASE_C_OBSTACLE,
    CASE_C_STEADY_STATE_S,
    case_a_trajectory,
    case_b_trajectory,
    case_c_trajectory,
)
from birotor_planner.paths import ArclengthTrajectory, LinePath
from birotor_planner.polynomial import REST_TO_REST_PEAK_SPEED

SQRT2 = math.sqrt(2.0)


def assert_at_rest(point, position, atol=1e-9):
    np.testing.assert_allclose(point.position, position, atol=atol, rtol=0)
    for derivative in (point.velocity, point.acceleration, point.jerk):
        np.testing.assert_allclose(derivative, 0.0, atol=atol)


def test_case_a():
    trajectory = case_a_trajectory()
    assert trajectory.duration_s == 20.0
    assert_at_rest(trajectory.sample(0.0), (1, 1, 1))
    assert_at_rest(trajectory.sample(20.0), (0, 0, 0))
    mid = trajectory.sample(10.0)
    np.testing.assert_allclose(mid.position, (0.5, 0.5, 0.5), atol=1e-12)
    expected_speed = REST_TO_REST_PEAK_SPEED * math.sqrt(3.0) / 20.0  # 0.1894 m/s
    assert np.linalg.norm(mid.velocity) == pytest.approx(expected_speed, rel=1e-12)
    np.testing.assert_allclose(mid.velocity / np.linalg.norm(mid.velocity),
                               -np.ones(3) / math.sqrt(3.0), atol=1e-12)


def test_case_a_with_steady_state_and_case_b():
    trajectory = case_a_trajectory(steady_state_s=CASE_A_STEADY_STATE_S)
    assert trajectory.duration_s == 30.0
    assert_at_rest(trajectory.sample(25.0), (0, 0, 0))
    ts = np.linspace(0, 20, 41)
    np.testing.assert_array_equal(case_b_trajectory().sample_many(ts).derivatives,
                                  case_a_trajectory().sample_many(ts).derivatives)


def test_case_c_waypoints_and_timing():
    trajectory = case_c_trajectory()
    assert trajectory.duration_s == 45.0
    np.testing.assert_allclose(trajectory.start_times_s, [0.0, 20.0])
    assert_at_rest(trajectory.sample(0.0), (0.5, 0.5, 1.0))
    assert_at_rest(trajectory.sample(20.0), (0.5, 0.5, 0.0))
    assert_at_rest(trajectory.sample(45.0), (0.0, 0.0, 0.0))
    # Middle of the arc (s(T/2) = L/2): away from the landing point at the obstacle's height.
    np.testing.assert_allclose(trajectory.sample(10.0).position,
                               (0.5 + 0.5 / SQRT2, 0.5 + 0.5 / SQRT2, 0.5), atol=1e-12)


def test_case_c_semicircle_keeps_radius_from_obstacle():
    trajectory = case_c_trajectory()
    samples = trajectory.sample_many(np.linspace(0.0, 20.0, 2001))
    distance = np.linalg.norm(samples.position - np.array(CASE_C_OBSTACLE), axis=1)
    np.testing.assert_allclose(distance, 0.5, atol=1e-12)
    # The arc lies in the vertical plane through the obstacle spanned by z and (1, 1, 0).
    normal = np.array([1.0, -1.0, 0.0]) / SQRT2
    np.testing.assert_allclose((samples.position - CASE_C_OBSTACLE) @ normal, 0.0, atol=1e-12)
    arc = trajectory.pieces[0]
    s_dot = arc.arclength(samples.times_s)[1]
    np.testing.assert_allclose(np.linalg.norm(samples.velocity, axis=1), s_dot, atol=1e-12)
    peak = np.linalg.norm(samples.velocity, axis=1).max()
    assert peak == pytest.approx(REST_TO_REST_PEAK_SPEED * 0.5 * math.pi / 20.0, rel=1e-9)


def test_case_c_line_to_landing_point():
    trajectory = case_c_trajectory()
    line = trajectory.pieces[1]
    assert isinstance(line, ArclengthTrajectory) and isinstance(line.path, LinePath)
    samples = trajectory.sample_many(np.linspace(20.0, 45.0, 1001))
    assert line.path.distance_to(samples.position).max() < 1e-9
    np.testing.assert_allclose(samples.position[:, 2], 0.0, atol=1e-12)
    along = samples.position @ np.array([1.0, 1.0, 0.0]) / SQRT2
    assert np.all(np.diff(along) <= 1e-15)  # monotone towards the origin
    s_dot = line.arclength(samples.times_s - 20.0)[1]
    np.testing.assert_allclose(np.linalg.norm(samples.velocity, axis=1), s_dot, atol=1e-12)


@pytest.mark.parametrize('offset_s', [-1e-9, 0.0, 1e-9])
def test_case_c_continuity_at_join(offset_s):
    trajectory = case_c_trajectory()
    point = trajectory.sample(20.0 + offset_s)
    np.testing.assert_allclose(point.position, (0.5, 0.5, 0.0), atol=1e-9)
    np.testing.assert_allclose(point.velocity, 0.0, atol=1e-9)
    np.testing.assert_allclose(point.acceleration, 0.0, atol=1e-9)


def test_case_c_options():
    trajectory = case_c_trajectory(bulge_direction=(-1, 0, 0),
                                   steady_state_s=CASE_C_STEADY_STATE_S)
    assert trajectory.duration_s == 50.0
    np.testing.assert_allclose(trajectory.sample(10.0).position, (0.0, 0.5, 0.5), atol=1e-12)
    assert_at_rest(trajectory.sample(47.0), (0, 0, 0))
    other = case_c_trajectory(landing_point=(2.0, 0.5, 0.0))
    # Default bulge is away from the landing point: towards -x here.
    np.testing.assert_allclose(other.sample(10.0).position, (0.0, 0.5, 0.5), atol=1e-12)
    assert_at_rest(other.sample(45.0), (2.0, 0.5, 0.0))
