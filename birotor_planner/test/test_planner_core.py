"""The planner node's heartbeat logic (planner_core.py), without ROS."""

import numpy as np

from birotor_msgs_py.samples import odometry_sample_from_fields
from birotor_node_kit.parameters import resolve_parameters
from birotor_planner.planner_core import MODE_EMERGENCY_LANDING, MODE_RECOVERY, PlannerCore
from birotor_planner.planner_parameters import PARAMETERS, planner_setup_from_parameters
from birotor_planner.schedule import Phase

PERIOD_NS = 10_000_000
NOMINAL = 0


def _core(**overrides) -> PlannerCore:
    values = resolve_parameters(PARAMETERS, {'mission.waypoints': [0.0, 0.0, 1.5],
                                             **overrides})
    return PlannerCore(planner_setup_from_parameters(values))


def _odometry(stamp_ns: int, position=(0.0, 0.0, 1.5)):
    return odometry_sample_from_fields(stamp_ns, position, (1.0, 0.0, 0.0, 0.0),
                                       (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


def test_each_heartbeat_gets_its_setpoint_from_the_mission():
    core = _core()
    reaction = core.on_heartbeat(5 * PERIOD_NS, NOMINAL)
    assert reaction.landing is None and reaction.setpoint_stamps_ns == [5 * PERIOD_NS]
    np.testing.assert_allclose(core.setpoint(5 * PERIOD_NS).point.position, [0.0, 0.0, 1.5])


def test_the_landing_is_planned_from_the_odometry_lookahead_periods_before_the_switch():
    core = _core()
    core.add_odometry(4 * PERIOD_NS, _odometry(4 * PERIOD_NS, (0.2, 0.0, 1.5)))
    core.add_odometry(5 * PERIOD_NS, _odometry(5 * PERIOD_NS, (0.9, 0.0, 1.5)))
    reaction = core.on_heartbeat(6 * PERIOD_NS, MODE_EMERGENCY_LANDING)
    assert reaction.landing.state.stamp_ns == 4 * PERIOD_NS  # 6 - lookahead (2)
    assert reaction.setpoint_stamps_ns == [6 * PERIOD_NS]
    np.testing.assert_allclose(core.setpoint(6 * PERIOD_NS).point.position, [0.2, 0.0, 1.5],
                               atol=1e-6)


def test_heartbeats_wait_for_the_odometry_of_the_switch_then_follow_the_plan():
    core = _core()
    assert core.on_heartbeat(6 * PERIOD_NS, MODE_EMERGENCY_LANDING).setpoint_stamps_ns == []
    assert core.waiting_for_odometry
    assert core.on_heartbeat(7 * PERIOD_NS, MODE_EMERGENCY_LANDING).setpoint_stamps_ns == []
    reaction = core.add_odometry(4 * PERIOD_NS, _odometry(4 * PERIOD_NS))
    assert not core.waiting_for_odometry and reaction.landing is not None
    assert reaction.setpoint_stamps_ns == [6 * PERIOD_NS, 7 * PERIOD_NS]


def test_a_case_trajectory_starts_at_the_switch_without_odometry():
    core = _core(**{'landing.trajectory': 'case_a'})
    reaction = core.on_heartbeat(0, MODE_EMERGENCY_LANDING)
    assert reaction.landing.report is None and reaction.setpoint_stamps_ns == [0]
    np.testing.assert_allclose(core.setpoint(0).point.position, [1.0, 1.0, 1.0])
    start_s, times, positions = core.path()
    assert start_s == 0.0 and positions.shape == (len(times), 3)


def test_recovery_holds_the_switch_odometry_then_plans_from_the_recovered_one():
    core = _core()
    core.add_odometry(4 * PERIOD_NS, _odometry(4 * PERIOD_NS, (0.3, -0.1, 1.4)))
    reaction = core.on_heartbeat(6 * PERIOD_NS, MODE_RECOVERY)
    assert reaction.landing.hold and reaction.landing.report is None
    assert reaction.landing.state.stamp_ns == 4 * PERIOD_NS
    held = core.setpoint(50 * PERIOD_NS)
    assert held.phase == Phase.RECOVERY
    np.testing.assert_allclose(held.point.position, [0.3, -0.1, 1.4])
    np.testing.assert_allclose(held.point.velocity, 0.0)
    # still RECOVERY: no new start
    assert core.on_heartbeat(7 * PERIOD_NS, MODE_RECOVERY).landing is None
    core.add_odometry(58 * PERIOD_NS, _odometry(58 * PERIOD_NS, (0.5, 0.2, 1.3)))
    reaction = core.on_heartbeat(60 * PERIOD_NS, MODE_EMERGENCY_LANDING)
    assert not reaction.landing.hold and reaction.landing.state.stamp_ns == 58 * PERIOD_NS
    start = core.setpoint(60 * PERIOD_NS)
    assert start.phase == Phase.EMERGENCY_LANDING
    np.testing.assert_allclose(start.point.position, [0.5, 0.2, 1.3], atol=1e-6)


def test_recovery_waits_for_the_odometry_of_its_switch():
    core = _core()
    assert core.on_heartbeat(6 * PERIOD_NS, MODE_RECOVERY).setpoint_stamps_ns == []
    assert core.waiting_for_odometry
    reaction = core.add_odometry(4 * PERIOD_NS, _odometry(4 * PERIOD_NS, (0.1, 0.0, 1.5)))
    assert reaction.landing.hold and reaction.setpoint_stamps_ns == [6 * PERIOD_NS]


def test_a_case_trajectory_ignores_recovery():
    core = _core(**{'landing.trajectory': 'case_a'})
    assert core.on_heartbeat(0, MODE_RECOVERY).landing is None
