"""Emergency-landing planner: limits, shortest duration, moving start, infeasibility."""

import math

import numpy as np
import pytest

from birotor_planner.cases import case_a_trajectory
from birotor_planner.landing import (
    DEFAULT_LIMITS,
    InfeasiblePlanError,
    InfeasibleReason,
    LandingLimits,
    limit_violations,
    plan_emergency_landing,
    rest_to_rest_min_duration,
    shortest_duration,
    shortest_feasible_duration,
    tilt_and_thrust_ratio,
    trajectory_peaks,
)
from birotor_planner.polynomial import PolynomialSegment

FINE_SAMPLES = 20001


def fine_violations(trajectory, limits, floor_z_m=None):
    peaks = trajectory_peaks(trajectory, limits.gravity_mps2, n_samples=FINE_SAMPLES)
    return limit_violations(peaks, limits, floor_z_m, slack=1e-9)


def test_tilt_and_thrust_ratio_formula():
    g = 9.81
    theta = 0.3
    tilt, ratio = tilt_and_thrust_ratio(
        [(g * math.tan(theta), 0, 0), (0, 0, -g), (0, 0, -2 * g), (0, 0, 0.5 * g), (0, 0, 0)], g
    )
    np.testing.assert_allclose(tilt, [theta, 0.0, math.pi, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(ratio, [1 / math.cos(theta), 0.0, 1.0, 1.5, 1.0], atol=1e-12)


@pytest.mark.parametrize(
    'kwargs',
    [{'max_speed_mps': 0.0}, {'max_acceleration_mps2': -1.0}, {'max_tilt_rad': math.pi / 2},
     {'max_tilt_rad': 0.0}, {'thrust_margin': 0.0}, {'gravity_mps2': math.nan},
     {'max_undershoot_m': -0.1}, {'max_speed_mps': math.nan}],
)
def test_limits_validation(kwargs):
    with pytest.raises(ValueError):
        LandingLimits(**kwargs)


LOOSE = {'max_speed_mps': 10.0, 'max_acceleration_mps2': 10.0, 'max_tilt_rad': 1.2,
         'thrust_margin': 2.0}
REST_CASES = {
    # name: (start, limits, expected binding limit); landing point = origin
    'speed': ((10.0, 0.0, 1.0), {**LOOSE, 'max_speed_mps': 0.5}, 'max_speed_mps'),
    'acceleration': ((1.0, 0.0, 0.0), {**LOOSE, 'max_acceleration_mps2': 0.2},
                     'max_acceleration_mps2'),
    'tilt': ((2.0, 0.0, 0.0), {**LOOSE, 'max_tilt_rad': 0.05}, 'max_tilt_rad'),
    'thrust': ((0.0, 0.0, 3.0), {**LOOSE, 'thrust_margin': 0.02}, 'thrust_margin'),
    'thrust_diagonal': ((1.0, 1.0, 1.0), {**LOOSE, 'thrust_margin': 0.01}, 'thrust_margin'),
    'tilt_diagonal': ((3.0, -1.0, 2.0), {**LOOSE, 'max_tilt_rad': 0.02}, 'max_tilt_rad'),
    'case_a_defaults': ((1.0, 1.0, 1.0), {}, 'max_speed_mps'),
}


@pytest.mark.parametrize('name', sorted(REST_CASES))
def test_shortest_rest_to_rest_respects_limits_and_is_tight(name):
    start, limit_kwargs, binding = REST_CASES[name]
    limits = LandingLimits(**limit_kwargs)
    plan = plan_emergency_landing(start, limits=limits, min_duration_s=0.1)
    assert plan.limiting_factor == binding
    assert plan.duration_s == pytest.approx(
        shortest_feasible_duration(start, limits=limits, min_duration_s=0.1), rel=1e-15)
    assert fine_violations(plan.trajectory, limits, 0.0) == ()
    shorter = PolynomialSegment.rest_to_rest(start, (0, 0, 0), 0.95 * plan.duration_s)
    broken = fine_violations(shorter, limits)
    assert binding in {v.limit_name for v in broken}


@pytest.mark.parametrize('name', ['speed', 'acceleration', 'tilt', 'thrust', 'tilt_diagonal'])
def test_search_agrees_with_closed_form(name):
    start, limit_kwargs, binding = REST_CASES[name]
    limits = LandingLimits(**limit_kwargs)
    closed, closed_binding = rest_to_rest_min_duration(np.negative(start), limits)
    searched, searched_binding = shortest_duration(
        lambda T: PolynomialSegment.rest_to_rest(start, (0, 0, 0), T), limits, 0.1, 500.0)
    assert searched == pytest.approx(closed, rel=2e-4)
    assert searched >= closed
    assert searched_binding == closed_binding == binding


def test_closed_form_numbers_case_a():
    # |d| = sqrt 3 m; default v_max = 1 m/s: T = 35/16 sqrt 3 = 3.789 s.
    duration, binding = rest_to_rest_min_duration((-1, -1, -1), DEFAULT_LIMITS)
    assert duration == pytest.approx(35 / 16 * math.sqrt(3), rel=1e-12)
    assert binding == 'max_speed_mps'


MOVING_STATES = {
    'sideways': ((1, 1, 1), (0.5, 0, 0), (0.2, 0, 0.1), (0, 0, 0)),
    'descending': ((1, 1, 1), (0.3, -0.2, -0.5), (0.2, 0, 0.1), (0, 0, 0)),
    'climbing_with_jerk': ((-2, 1, 3), (-0.3, 0.4, 0.2), (0, 0, -0.5), (0.1, 0, -0.2)),
    'towards_target': ((4, 0, 2), (-0.6, 0, -0.3), (0, 0, 0), (0, 0, 0)),
}


@pytest.mark.parametrize('name', sorted(MOVING_STATES))
def test_plan_from_moving_state(name):
    p, v, a, j = MOVING_STATES[name]
    plan = plan_emergency_landing(p, v, a, jerk=j)
    start = plan.trajectory.sample(0.0)
    for got, want in ((start.position, p), (start.velocity, v), (start.acceleration, a),
                      (start.jerk, j)):
        np.testing.assert_allclose(got, want, atol=1e-9, rtol=0)
    end = plan.trajectory.sample(plan.duration_s)
    np.testing.assert_allclose(end.position, (0, 0, 0), atol=1e-9)
    for derivative in (end.velocity, end.acceleration, end.jerk):
        np.testing.assert_allclose(derivative, 0.0, atol=1e-9)
    held = plan.trajectory.sample(plan.duration_s + 30.0)
    np.testing.assert_allclose(held.position, (0, 0, 0), atol=1e-9)
    np.testing.assert_array_equal(held.velocity, 0.0)
    assert plan.trajectory.duration_s == plan.duration_s
    floor = min(p[2], 0.0)
    assert fine_violations(plan.trajectory, DEFAULT_LIMITS, floor) == ()
    assert plan.peaks.min_z_m >= floor - 1e-9
    assert plan.limiting_factor in {'max_speed_mps', 'max_acceleration_mps2', 'max_tilt_rad',
                                    'thrust_margin'}
    shorter = PolynomialSegment.from_boundary(p, v, a, j, (0, 0, 0), None, None, None,
                                              0.95 * plan.duration_s)
    assert fine_violations(shorter, DEFAULT_LIMITS, floor)


def test_ground_floor_limits_long_durations():
    # Descending fast near the ground: long durations would dip below z = 0.
    p, v, a = (0.0, 0.0, 1.0), (0.3, -0.2, -0.5), (0.2, 0.0, 0.1)
    too_long = PolynomialSegment.from_boundary(p, v, a, None, (0, 0, 0), None, None, None, 15.0)
    assert {x.limit_name for x in fine_violations(too_long, DEFAULT_LIMITS, 0.0)} \
        == {'max_undershoot_m'}
    with pytest.raises(InfeasiblePlanError) as error:
        plan_emergency_landing(p, v, a, duration_s=15.0)
    assert error.value.reason is InfeasibleReason.DURATION_VIOLATES_LIMITS
    assert 'lowest height' in str(error.value)
    plan = plan_emergency_landing(p, v, a)
    assert plan.peaks.min_z_m >= -1e-9
    relaxed = LandingLimits(max_undershoot_m=1.0)
    assert plan_emergency_landing(p, v, a, duration_s=15.0, limits=relaxed).duration_s == 15.0


def test_given_duration_reproduces_case_a():
    plan = plan_emergency_landing((1, 1, 1), duration_s=20.0)
    assert plan.limiting_factor == 'given' and plan.duration_s == 20.0
    reference = case_a_trajectory()
    ts = np.linspace(-1, 25, 53)
    np.testing.assert_allclose(plan.trajectory.sample_many(ts).derivatives,
                               reference.sample_many(ts).derivatives, atol=1e-12)


def test_min_duration_floor():
    plan = plan_emergency_landing((0.01, 0.0, 0.0), min_duration_s=2.0)
    assert plan.duration_s == 2.0 and plan.limiting_factor == 'min_duration_s'
    moving = plan_emergency_landing((0.01, 0.0, 0.0), (0.01, 0, 0), min_duration_s=2.0)
    assert moving.duration_s == 2.0 and moving.limiting_factor == 'min_duration_s'


def test_out_of_reach_from_rest():
    with pytest.raises(InfeasiblePlanError, match='max_duration_s') as error:
        plan_emergency_landing((300.0, 0.0, 5.0))
    assert error.value.reason is InfeasibleReason.OUT_OF_REACH
    assert 'max_speed_mps' in str(error.value)


def test_out_of_reach_from_moving_state():
    # 0.9 m/s away from the target with v_max = 1 m/s: every single septic overshoots.
    with pytest.raises(InfeasiblePlanError, match='no duration') as error:
        plan_emergency_landing((1, 1, 1), (0.9, 0, 0), (0.2, 0, 0.1))
    assert error.value.reason is InfeasibleReason.OUT_OF_REACH
    assert 'speed' in str(error.value)


@pytest.mark.parametrize(
    'velocity, acceleration, quantity',
    [((2.0, 0, 0), (0, 0, 0), 'speed'), ((0, 0, 0.1), (3.0, 0, 0), 'acceleration'),
     ((0, 0, 0.1), (0, 0, -9.81 * 1.1), 'tilt')],
)
def test_initial_state_outside_limits(velocity, acceleration, quantity):
    with pytest.raises(InfeasiblePlanError, match=quantity) as error:
        plan_emergency_landing((1, 1, 1), velocity, acceleration,
                               limits=LandingLimits(max_acceleration_mps2=20.0)
                               if quantity == 'tilt' else DEFAULT_LIMITS)
    assert error.value.reason is InfeasibleReason.INITIAL_STATE_OUTSIDE_LIMITS


def test_given_duration_too_short():
    with pytest.raises(InfeasiblePlanError, match='speed') as error:
        plan_emergency_landing((1, 1, 1), duration_s=1.0)
    assert error.value.reason is InfeasibleReason.DURATION_VIOLATES_LIMITS


@pytest.mark.parametrize(
    'kwargs',
    [{'position': (np.nan, 0, 1)}, {'velocity': (0, np.inf, 0)},
     {'acceleration': (0, 0, np.nan)}, {'landing_point': (np.nan, 0, 0)},
     {'jerk': (np.nan, 0, 0)}, {'duration_s': np.nan}, {'max_duration_s': np.inf}],
)
def test_non_finite_input_rejected(kwargs):
    arguments = {'position': (1, 1, 1), **kwargs}
    with pytest.raises(InfeasiblePlanError, match='finite') as error:
        plan_emergency_landing(**arguments)
    assert error.value.reason is InfeasibleReason.NON_FINITE_INPUT
    assert isinstance(error.value, ValueError)


@pytest.mark.parametrize(
    'kwargs',
    [{'position': (1, 1)}, {'min_duration_s': 5.0, 'max_duration_s': 2.0},
     {'min_duration_s': 0.0}, {'duration_s': -1.0}, {'limits': {'max_speed_mps': 1.0}}],
)
def test_invalid_arguments_rejected(kwargs):
    arguments = {'position': (1, 1, 1), **kwargs}
    with pytest.raises(InfeasiblePlanError) as error:
        plan_emergency_landing(**arguments)
    assert error.value.reason is InfeasibleReason.INVALID_ARGUMENT


def test_landing_point_default_is_origin_and_custom_point():
    plan = plan_emergency_landing((1, 2, 3), (0.1, 0, 0), (0, 0, 0))
    np.testing.assert_allclose(plan.trajectory.end_position, (0, 0, 0), atol=1e-12)
    roof = plan_emergency_landing((1, 2, 3), (0.1, 0, 0), (0, 0, 0), landing_point=(2, 2, 4))
    np.testing.assert_allclose(roof.trajectory.sample(1e3).position, (2, 2, 4), atol=1e-12)


@pytest.mark.parametrize('bounds', [(0.0, 10.0), (5.0, 2.0), (1.0, math.inf)])
def test_shortest_duration_rejects_bad_bounds(bounds):
    with pytest.raises(ValueError):
        shortest_duration(lambda T: PolynomialSegment.rest_to_rest((0, 0, 1), (0, 0, 0), T),
                          DEFAULT_LIMITS, *bounds)
