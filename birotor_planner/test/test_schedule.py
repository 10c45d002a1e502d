"""The flight's reference schedule: nominal mission, landing plan with fallbacks, re-plan."""

import math

import numpy as np
import pytest

from birotor_planner.cases import case_a_trajectory
from birotor_planner.landing import InfeasiblePlanError, LandingLimits
from birotor_planner.mission import nominal_mission
from birotor_planner.schedule import Phase, ReferenceSchedule

LIMITS = LandingLimits(max_speed_mps=0.5, max_acceleration_mps2=0.5)


def schedule() -> ReferenceSchedule:
    return ReferenceSchedule(nominal_mission([[0.0, 0.0, 1.5], [1.0, 1.0, 1.5]], 4.0), LIMITS)


def test_nominal_mission_from_time_zero():
    s = schedule()
    point = s.sample(0.0)
    assert point.phase == Phase.NOMINAL and point.plan_id == 0
    np.testing.assert_allclose(point.point.position, [0.0, 0.0, 1.5])
    np.testing.assert_allclose(s.sample(10.0).point.position, [1.0, 1.0, 1.5])
    assert s.sample(10.0).phase == Phase.NOMINAL


def test_landing_plan_starts_exactly_at_the_state_and_ends_on_hold():
    s = schedule()
    report = s.plan_landing(5.0, [1.0, 1.0, 1.5], [0.1, 0.0, -0.05])
    assert report.fallback == ''
    start = s.sample(5.0)
    assert start.phase == Phase.EMERGENCY_LANDING and start.plan_id == 1
    np.testing.assert_allclose(start.point.position, [1.0, 1.0, 1.5], atol=1e-9)
    np.testing.assert_allclose(start.point.velocity, [0.1, 0.0, -0.05], atol=1e-9)
    end = s.sample(5.0 + report.duration_s + 1.0)
    assert end.phase == Phase.HOLD
    np.testing.assert_allclose(end.point.position, [0.0, 0.0, 0.0], atol=1e-9)


def test_infeasible_within_limits_falls_back_and_says_so():
    s = schedule()
    report = s.plan_landing(5.0, [1.0, 1.0, 1.5], [3.0, 0.0, 0.0])
    assert report.fallback != ''
    np.testing.assert_allclose(s.sample(5.0).point.velocity, [3.0, 0.0, 0.0], atol=1e-9)


def test_non_finite_state_is_refused():
    with pytest.raises(InfeasiblePlanError):
        schedule().plan_landing(5.0, [math.nan, 0.0, 1.0], [0.0, 0.0, 0.0])


def test_refused_replan_keeps_the_plan():
    s = schedule()
    s.plan_landing(5.0, [1.0, 1.0, 1.5], [0.0, 0.0, 0.0])
    before = (s.plan_id, s.sample(6.0).point.position.copy())
    with pytest.raises(InfeasiblePlanError):
        s.replan(6.0, [1.0, 1.0, 1.5], [0.0, 0.0, 0.0], [500.0, 0.0, 0.0])
    assert s.plan_id == before[0]
    np.testing.assert_array_equal(s.sample(6.0).point.position, before[1])


def test_given_landing_trajectory_starts_at_its_start_time():
    s = schedule()
    s.use_landing_trajectory(case_a_trajectory(), 2.0)
    np.testing.assert_allclose(s.sample(2.0).point.position, [1.0, 1.0, 1.0])
    np.testing.assert_allclose(s.sample(22.5).point.position, [0.0, 0.0, 0.0], atol=1e-12)
    assert s.sample(22.5).phase == Phase.HOLD
