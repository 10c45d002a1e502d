"""Nominal mission: hover point, waypoints with given or limit-derived durations, dwell."""

import numpy as np
import pytest

from birotor_planner.landing import (
    DEFAULT_LIMITS,
    LandingLimits,
    limit_violations,
    trajectory_peaks,
)
from birotor_planner.mission import nominal_mission
from birotor_planner.trajectory import HoldTrajectory, PiecewiseTrajectory

WAYPOINTS = [(0, 0, 1), (2, 0, 1), (2, 2, 2), (0, 0, 1)]


def test_hover_point():
    trajectory = nominal_mission((1.0, -1.0, 1.5), dwell_s=30.0)
    assert isinstance(trajectory, HoldTrajectory) and trajectory.duration_s == 30.0
    for t in (0.0, 15.0, 100.0):
        point = trajectory.sample(t)
        np.testing.assert_array_equal(point.position, (1.0, -1.0, 1.5))
        np.testing.assert_array_equal(point.velocity, 0.0)


def test_waypoints_with_given_durations_and_dwell():
    trajectory = nominal_mission(WAYPOINTS, durations_s=[4.0, 5.0, 6.0], dwell_s=2.0)
    assert isinstance(trajectory, PiecewiseTrajectory)
    assert trajectory.duration_s == pytest.approx(4 * 2.0 + 15.0)
    arrivals = [2.0, 8.0, 15.0, 23.0]  # dwell 2 at start, then leg + dwell
    for arrival, waypoint in zip(arrivals, WAYPOINTS, strict=True):
        np.testing.assert_allclose(trajectory.sample(arrival - 2.0).position, waypoint,
                                   atol=1e-12)  # arrival
        point = trajectory.sample(arrival - 1.0)  # mid-dwell
        np.testing.assert_allclose(point.position, waypoint, atol=1e-12)
        np.testing.assert_array_equal(point.velocity, 0.0)
    for join in trajectory.start_times_s[1:]:
        a, b = trajectory.sample(join - 1e-9), trajectory.sample(join + 1e-9)
        np.testing.assert_allclose(a.velocity, b.velocity, atol=1e-9)
        np.testing.assert_allclose(a.acceleration, b.acceleration, atol=1e-9)


@pytest.mark.parametrize('limits', [DEFAULT_LIMITS, LandingLimits(max_speed_mps=0.3),
                                    LandingLimits(max_acceleration_mps2=0.1)])
def test_waypoints_with_limit_derived_durations(limits):
    trajectory = nominal_mission(WAYPOINTS, limits=limits, min_segment_duration_s=0.5)
    assert len(trajectory.pieces) == 3
    for leg in trajectory.pieces:
        peaks = trajectory_peaks(leg, limits.gravity_mps2, n_samples=20001)
        assert limit_violations(peaks, limits) == ()
        shorter_peaks = trajectory_peaks(
            type(leg).rest_to_rest(leg.start_position, leg.end_position, 0.95 * leg.duration_s))
        assert limit_violations(shorter_peaks, limits)
    np.testing.assert_allclose(trajectory.sample(1e3).position, WAYPOINTS[-1], atol=1e-12)


def test_single_duration_for_all_legs_and_repeated_waypoint():
    trajectory = nominal_mission([(0, 0, 1), (0, 0, 1), (1, 0, 1)], durations_s=3.0)
    assert trajectory.duration_s == 6.0
    np.testing.assert_allclose(trajectory.sample(1.5).position, (0, 0, 1))
    floored = nominal_mission([(0, 0, 1), (0, 0, 1)], min_segment_duration_s=2.0)
    assert floored.duration_s == 2.0


@pytest.mark.parametrize(
    'kwargs',
    [{'waypoints': []}, {'waypoints': [(0, 0)]}, {'waypoints': [(0, 0, np.nan)]},
     {'waypoints': WAYPOINTS, 'durations_s': [1.0, 2.0]},
     {'waypoints': WAYPOINTS, 'durations_s': 0.0},
     {'waypoints': WAYPOINTS, 'dwell_s': -1.0},
     {'waypoints': WAYPOINTS, 'dwell_s': [1.0, 2.0]}],
)
def test_invalid_missions_rejected(kwargs):
    with pytest.raises(ValueError):
        nominal_mission(**kwargs)
