"""The planner node over real DDS: setpoints per heartbeat, the landing plan, case A, service.

`planner` runs as a subprocess with use_sim_time (as the launcher runs it); the test node
plays the mode manager (FlightMode heartbeats) and the simulator (odometry). Waits poll a
condition with a timeout. The planner must get the same result whatever the arrival order of
odometry and heartbeats (it waits for the exact odometry sample it plans from), so the tests
publish without pacing.
"""

from geometry_msgs.msg import Point
from nav_msgs.msg import Odometry, Path
import numpy as np
import pytest
from rclpy.time import Time

from birotor_msgs.msg import FlightMode, TrajectorySetpoint
from birotor_msgs.srv import PlanLanding
from birotor_msgs_py import topics
from birotor_msgs_py.conversions import odometry_message
from birotor_node_kit.executor import PASSIVE_ATTRIBUTE
from birotor_node_kit.stamps import from_nanoseconds, to_nanoseconds
from birotor_planner.landing import LandingLimits, plan_emergency_landing
from birotor_planner.planner_node import PlannerNode
from birotor_testing import NodeProcess, RosTestNode, in_process_node

PERIOD_NS = 10_000_000
LOOKAHEAD = 2
HOVER_POINT = (0.0, 0.0, 1.5)
NOMINAL, LANDING, HOLD = (TrajectorySetpoint.PHASE_NOMINAL,
                          TrajectorySetpoint.PHASE_EMERGENCY_LANDING,
                          TrajectorySetpoint.PHASE_HOLD)


def ros_after(process: NodeProcess) -> RosTestNode:
    """The test's node, joining once the node under test is up (quick discovery)."""
    return RosTestNode('planner_node_test', after=[process])


def planner(**parameters) -> NodeProcess:
    return NodeProcess('birotor_planner', 'planner',
                       {'use_sim_time': True, 'lookahead_periods': LOOKAHEAD,
                        'mission.waypoints': list(HOVER_POINT), **parameters})


def stamps_ns(messages) -> list[int]:
    return [to_nanoseconds(m.header.stamp) for m in messages]


def vector(v) -> list[float]:
    return [v.x, v.y, v.z]


def heartbeat_message(stamp_ns: int, mode: int) -> FlightMode:
    """The mode manager's heartbeat stamped stamp_ns (motor 2 failed in the emergency)."""
    message = FlightMode(mode=mode)
    if mode == FlightMode.MODE_EMERGENCY_LANDING:
        message.failed_motor, message.motors_off = 2, [False, True, False, True]
    message.header.stamp = from_nanoseconds(stamp_ns)
    return message


class Graph:
    """Heartbeat and odometry publishers, setpoint and path inboxes."""

    def __init__(self, ros: RosTestNode, process: NodeProcess) -> None:
        self.ros, self.process = ros, process
        self.modes = ros.node.create_publisher(FlightMode, topics.FLIGHT_MODE,
                                               topics.QOS_LATCHED_STREAM)
        self.odometry = ros.node.create_publisher(Odometry, topics.ODOMETRY, topics.QOS_STREAM)
        self.setpoints = ros.collect(TrajectorySetpoint, topics.TRAJECTORY_SETPOINT,
                                     topics.QOS_STREAM)
        for publisher in (self.modes, self.odometry):
            ros.wait_for_subscribers(publisher, processes=[process])
        ros.wait_for_publishers(self.setpoints.subscription, processes=[process])

    def heartbeat(self, stamp_ns: int, mode: int) -> None:
        self.modes.publish(heartbeat_message(stamp_ns, mode))

    def send_odometry(self, stamp_ns: int, position, velocity) -> None:
        self.odometry.publish(odometry_message(stamp_ns, position, velocity,
                                               (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))

    def wait_for_setpoints(self, count: int) -> None:
        self.ros.wait_for(lambda: len(self.setpoints) >= count, 10.0, f'{count} setpoints',
                          [self.process])

    def latched_path(self) -> Path:
        """The path as a subscriber that joins now sees it (transient local, depth 1)."""
        paths = self.ros.collect(Path, topics.TRAJECTORY_PATH, topics.QOS_LATCHED)
        self.ros.wait_for(lambda: len(paths) > 0, 10.0, 'the latched path', [self.process])
        self.ros.node.destroy_subscription(paths.subscription)
        return paths[-1]


def test_planner_setpoint_per_heartbeat_with_its_stamp_and_latched_path():
    with planner(path_samples=50) as process, ros_after(process) as ros:
        graph = Graph(ros, process)
        stamps = [k * PERIOD_NS for k in range(12)]
        for stamp in stamps:
            graph.heartbeat(stamp, FlightMode.MODE_NOMINAL)
        graph.wait_for_setpoints(len(stamps))
        path = graph.latched_path()
        code = process.stop()
    process.assert_exit(0, code)
    assert stamps_ns(graph.setpoints) == stamps
    for setpoint in graph.setpoints:
        assert setpoint.header.frame_id == topics.WORLD_FRAME
        assert vector(setpoint.position) == list(HOVER_POINT)
        assert vector(setpoint.velocity) == [0.0, 0.0, 0.0]
        assert (setpoint.phase, setpoint.plan_id) == (NOMINAL, 0)
    assert path.header.frame_id == topics.WORLD_FRAME and len(path.poses) == 50
    assert all(vector(p.pose.position) == list(HOVER_POINT) for p in path.poses)


def test_planner_plans_the_landing_from_the_odometry_the_switch_was_decided_on():
    switch = 6  # heartbeats 0..5 NOMINAL, 6.. EMERGENCY_LANDING
    velocity = (0.5, -0.2, 0.1)

    def position(k: int) -> tuple[float, float, float]:
        return (0.3 + 0.005 * k, 0.2 - 0.002 * k, 1.5 + 0.001 * k + (0.05 if k % 2 else 0.0))

    with planner(path_samples=100) as process, ros_after(process) as ros:
        graph = Graph(ros, process)
        for k in range(switch + 3):
            mode = FlightMode.MODE_NOMINAL if k < switch else FlightMode.MODE_EMERGENCY_LANDING
            graph.heartbeat(k * PERIOD_NS, mode)
            graph.send_odometry(k * PERIOD_NS, position(k), velocity)
        graph.wait_for_setpoints(switch + 3)
        path = graph.latched_path()
        code = process.stop()
    process.assert_exit(0, code)
    assert stamps_ns(graph.setpoints) == [k * PERIOD_NS for k in range(switch + 3)]
    phases = [(s.phase, s.plan_id) for s in graph.setpoints]
    assert phases == [(NOMINAL, 0)] * switch + [(LANDING, 1)] * 3
    # The mode stamped s was decided on the odometry stamped s - lookahead: plan from it.
    decided = switch - LOOKAHEAD
    start_ns = decided * PERIOD_NS
    assert to_nanoseconds(path.header.stamp) == start_ns
    assert vector(path.poses[0].pose.position) == list(position(decided))
    assert vector(path.poses[-1].pose.position) == pytest.approx([0.0, 0.0, 0.0], abs=1e-9)
    plan = plan_emergency_landing(position(decided), velocity, (0.0, 0.0, 0.0),
                                  (0.0, 0.0, 0.0), LandingLimits())
    for setpoint in graph.setpoints[switch:]:
        expected = plan.trajectory.sample((to_nanoseconds(setpoint.header.stamp) - start_ns)
                                          * 1e-9)
        assert vector(setpoint.position) == pytest.approx(expected.position, abs=1e-9)
        assert vector(setpoint.velocity) == pytest.approx(expected.velocity, abs=1e-9)
        assert vector(setpoint.acceleration) == pytest.approx(expected.acceleration, abs=1e-9)
    # ... which starts at that state: the first landing setpoint is 2 periods into it.
    first = graph.setpoints[switch]
    lead_s = LOOKAHEAD * PERIOD_NS * 1e-9
    assert vector(first.position) == pytest.approx(
        np.add(position(decided), np.multiply(velocity, lead_s)), abs=1e-4)
    assert vector(first.velocity) == pytest.approx(velocity, abs=0.02)


def test_planner_case_a_reference_when_it_starts_in_emergency():
    with planner(**{'landing.trajectory': 'case_a'}) as process, ros_after(process) as ros:
        graph = Graph(ros, process)
        stamps = [0, 10_000_000_000, 25_000_000_000]  # 0, 10 s (halfway), 25 s (after 20 s)
        for stamp in stamps:
            graph.heartbeat(stamp, FlightMode.MODE_EMERGENCY_LANDING)
        graph.wait_for_setpoints(len(stamps))
        path = graph.latched_path()
        code = process.stop()
    process.assert_exit(0, code)
    start, middle, end = graph.setpoints
    assert stamps_ns(graph.setpoints) == stamps
    assert vector(start.position) == pytest.approx([1.0, 1.0, 1.0], abs=1e-12)
    assert vector(start.velocity) == pytest.approx([0.0, 0.0, 0.0], abs=1e-12)
    assert (start.phase, start.plan_id) == (LANDING, 1)
    # Rest to rest in 20 s, symmetric in time: halfway at 10 s, at rest at the origin after.
    assert vector(middle.position) == pytest.approx([0.5, 0.5, 0.5], abs=1e-9)
    assert middle.phase == LANDING
    assert vector(end.position) == pytest.approx([0.0, 0.0, 0.0], abs=1e-12)
    assert end.phase == HOLD
    assert to_nanoseconds(path.header.stamp) == 0
    assert vector(path.poses[0].pose.position) == pytest.approx([1.0, 1.0, 1.0], abs=1e-12)


def test_planner_plan_landing_service_refuses_an_unreachable_point_and_keeps_the_plan():
    here, far, home = (0.4, 0.0, 1.5), Point(x=1e4, y=0.0, z=0.0), Point(x=0.0, y=0.0, z=0.0)
    with planner() as process, ros_after(process) as ros:
        client = ros.node.create_client(PlanLanding, topics.PLAN_LANDING_SERVICE)
        graph = Graph(ros, process)
        no_odometry = ros.call(client, PlanLanding.Request(landing_point=home),
                               processes=[process])
        graph.send_odometry(0, here, (0.0, 0.0, 0.0))
        graph.heartbeat(0, FlightMode.MODE_NOMINAL)
        graph.wait_for_setpoints(1)
        refused = ros.call(client, PlanLanding.Request(landing_point=far), processes=[process])
        graph.heartbeat(PERIOD_NS, FlightMode.MODE_NOMINAL)
        graph.wait_for_setpoints(2)
        kept = graph.latched_path()
        accepted = ros.call(client, PlanLanding.Request(landing_point=home), processes=[process])
        graph.heartbeat(2 * PERIOD_NS, FlightMode.MODE_NOMINAL)
        graph.wait_for_setpoints(3)
        replanned = graph.latched_path()  # published before the service answered
        code = process.stop()
    process.assert_exit(0, code)
    assert not no_odometry.accepted and no_odometry.message == 'no odometry yet'
    assert not refused.accepted
    assert refused.message.startswith('refused, current plan kept:'), refused.message
    assert '10000' in refused.message or '1e+04' in refused.message, refused.message
    before, after_refusal, after_accept = graph.setpoints
    assert (after_refusal.phase, after_refusal.plan_id) == (NOMINAL, 0)
    assert vector(after_refusal.position) == vector(before.position) == list(HOVER_POINT)
    assert all(vector(p.pose.position) == list(HOVER_POINT) for p in kept.poses)
    assert accepted.accepted and accepted.planned_duration > 0.0, accepted.message
    assert (after_accept.phase, after_accept.plan_id) == (LANDING, 1)
    assert vector(replanned.poses[0].pose.position) == list(here)
    assert vector(replanned.poses[-1].pose.position) == pytest.approx([0.0] * 3, abs=1e-9)


@pytest.mark.parametrize('parameters, named', [
    ({'mission.waypoints': [1.0, 2.0]}, "parameter 'mission.waypoints'"),
    ({'landing.trajectory': 'case_z'}, "parameter 'landing.trajectory'"),
])
def test_planner_bad_parameter_exits_2_naming_it(parameters, named):
    with planner(**parameters) as process:
        code = process.wait_exit(20.0)
    process.assert_exit(2, code)
    assert f'[FATAL] invalid configuration: {named}' in process.stderr()


def test_odometry_wakes_the_planner_only_while_a_plan_waits_for_it():
    """The odometry subscription is passive (birotor_node_kit.executor) except while the plan
    of a switch waits for the odometry it was decided on."""
    with in_process_node(PlannerNode, use_sim_time=True) as node:
        def passive() -> bool:
            return getattr(node._odometry_sub, PASSIVE_ATTRIBUTE, False)

        assert passive()
        node._on_mode(heartbeat_message(5 * PERIOD_NS, FlightMode.MODE_NOMINAL))
        # decided on the odometry of 6 - lookahead, which has not come yet
        node._on_mode(heartbeat_message(6 * PERIOD_NS, FlightMode.MODE_EMERGENCY_LANDING))
        assert not passive(), 'a plan waiting for its odometry must be woken by it'
        zero = (0.0, 0.0, 0.0)
        node._on_odometry(odometry_message((6 - LOOKAHEAD) * PERIOD_NS, (0.0, 0.0, 1.5), zero,
                                           (1.0, 0.0, 0.0, 0.0), zero))
        assert not node._core.waiting_for_odometry, 'planned once the odometry came'
        assert passive()


def test_odometry_and_heartbeats_far_from_the_clock_are_refused():
    """An odometry 100 s ahead would prune every sample kept for the landing plan, and the
    plan would wait for ever for the odometry of its switch; a heartbeat 100 s ahead would
    publish a setpoint for it. Both refused; the switch then plans from the real sample."""
    with in_process_node(PlannerNode, use_sim_time=True) as node:
        node.get_clock().set_ros_time_override(Time(nanoseconds=500 * PERIOD_NS))
        setpoints = []
        node._setpoint_pub.publish = setpoints.append
        zero = (0.0, 0.0, 0.0)
        for k in (498, 500 + 10_000):  # the real one, then 100 s ahead
            node._on_odometry(odometry_message(k * PERIOD_NS, (0.0, 0.0, 1.5), zero,
                                               (1.0, 0.0, 0.0, 0.0), zero))
        assert sorted(node._core._odometry) == [498 * PERIOD_NS]
        node._on_mode(heartbeat_message((500 + 10_000) * PERIOD_NS, FlightMode.MODE_NOMINAL))
        assert setpoints == [] and node._stamps.refused == 2
        node._on_mode(heartbeat_message(500 * PERIOD_NS, FlightMode.MODE_EMERGENCY_LANDING))
        assert not node._core.waiting_for_odometry and len(setpoints) == 1
