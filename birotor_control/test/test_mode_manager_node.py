"""The mode manager node over real DDS: heartbeat, latching, scheduled faults, the service.

`mode_manager` runs as a subprocess with use_sim_time (as the launcher runs it) and no /clock,
so its sim-time timer stays quiet and every FlightMode comes from an odometry message of the
test. Waits poll a condition with a timeout.
"""

import math

from nav_msgs.msg import Odometry
import pytest
from rclpy.time import Time

from birotor_control.mode_manager_node import ModeManagerNode
from birotor_msgs.msg import FlightMode, MotorFault, Touchdown
from birotor_msgs.srv import Disarm, InjectFault
from birotor_msgs_py import topics
from birotor_msgs_py.conversions import flight_mode_sample, odometry_cdr, odometry_message
from birotor_msgs_py.samples import FlightModeSample
from birotor_node_kit.stamps import from_nanoseconds, to_nanoseconds
from birotor_testing import NodeProcess, RosTestNode, in_process_node

PERIOD_NS = 10_000_000


def ros_after(process: NodeProcess) -> RosTestNode:
    """The test's node, joining once the node under test is up (quick discovery)."""
    return RosTestNode('mode_manager_node_test', after=[process])


def mode_manager(**parameters) -> NodeProcess:
    return NodeProcess('birotor_control', 'mode_manager', {'use_sim_time': True, **parameters})


def stamps_ns(messages) -> list[int]:
    return [to_nanoseconds(m.header.stamp) for m in messages]


def hover_odometry(k: int) -> Odometry:
    zero = (0.0, 0.0, 0.0)
    return odometry_message(k * PERIOD_NS, (0.0, 0.0, 1.0), zero, (1.0, 0.0, 0.0, 0.0), zero)


def feed_odometry(ros, process, modes, steps: int, lookahead: int) -> None:
    """Odometry stamped 0 .. steps-1 periods; wait for the heartbeat of the last one."""
    publisher = ros.node.create_publisher(Odometry, topics.ODOMETRY, topics.QOS_STREAM)
    ros.wait_for_subscribers(publisher, processes=[process])
    for k in range(steps):
        publisher.publish(hover_odometry(k))
    last_ns = (steps - 1 + lookahead) * PERIOD_NS
    ros.wait_for(lambda: modes and to_nanoseconds(modes[-1].header.stamp) == last_ns, 10.0,
                 f'the heartbeat stamped {last_ns * 1e-9:.2f} s', [process])


@pytest.mark.parametrize('lookahead', [1, 2])
def test_mode_manager_heartbeat_is_stamped_ahead_and_latched(lookahead):
    steps = 10
    with mode_manager(lookahead_periods=lookahead) as process, ros_after(process) as ros:
        modes = ros.collect(FlightMode, topics.FLIGHT_MODE, topics.QOS_LATCHED_STREAM)
        ros.wait_for_publishers(modes.subscription, processes=[process])
        feed_odometry(ros, process, modes, steps, lookahead)
        # Late subscribers: depth 1 gets the newest heartbeat, depth 100 the whole history.
        newest = ros.collect(FlightMode, topics.FLIGHT_MODE, topics.QOS_LATCHED)
        history = ros.collect(FlightMode, topics.FLIGHT_MODE, topics.QOS_LATCHED_STREAM)
        expected = [k * PERIOD_NS for k in range(steps + lookahead)]
        ros.wait_for(lambda: newest and len(history) == len(expected), 10.0,
                     'the latched heartbeats', [process])
        code = process.stop()
    process.assert_exit(0, code)
    # The first odometry (t = 0) gives the modes of 0 .. lookahead, then t_k gives t_k + n T.
    assert stamps_ns(modes) == expected
    assert stamps_ns(history) == expected
    assert stamps_ns(newest)[-1] == expected[-1]
    for message in modes:
        assert message.mode == FlightMode.MODE_NOMINAL
        assert message.reason == FlightMode.REASON_STARTUP
        assert message.failed_motor == FlightMode.MOTOR_NONE
        assert list(message.motors_off) == [False] * 4


def test_mode_manager_scheduled_fault_released_ahead_and_modes_at_the_right_stamps():
    onset_ns, latency_ns = 10 * PERIOD_NS, PERIOD_NS
    parameters = {'faults.motors': [2], 'faults.effectiveness': [0.0],
                  'faults.onset_time_s': [onset_ns * 1e-9],
                  'detection_latency_s': latency_ns * 1e-9}
    with mode_manager(**parameters) as process, ros_after(process) as ros:
        modes = ros.collect(FlightMode, topics.FLIGHT_MODE, topics.QOS_LATCHED_STREAM)
        faults = ros.collect(MotorFault, topics.FAULT_INJECTED, topics.QOS_LATCHED_LIST)
        ros.wait_for_publishers(faults.subscription, processes=[process])
        feed_odometry(ros, process, modes, 20, lookahead=2)
        code = process.stop()
    process.assert_exit(0, code)
    assert len(faults) == 1
    fault = faults[0]
    assert (fault.motor, fault.effectiveness) == (2, 0.0)
    assert to_nanoseconds(fault.onset) == onset_ns
    # Released one period ahead of the onset, so the simulator holds it before that step.
    assert to_nanoseconds(fault.header.stamp) == onset_ns - PERIOD_NS
    detected_ns = onset_ns + latency_ns
    by_stamp = {to_nanoseconds(m.header.stamp): m for m in modes}
    assert len(by_stamp) == len(modes)
    for stamp, message in sorted(by_stamp.items()):
        if stamp < detected_ns:
            assert message.mode == FlightMode.MODE_NOMINAL, stamp
            assert list(message.motors_off) == [False] * 4
        elif stamp == detected_ns:
            assert message.mode == FlightMode.MODE_FAILURE_DETECTED
            assert message.reason == FlightMode.REASON_FAULT_DETECTED
            assert message.failed_motor == 2
            # the opposite motor is cut at the detection
            assert list(message.motors_off) == [False, True, False, True]
            assert to_nanoseconds(message.transition_stamp) == detected_ns
        elif message.mode == FlightMode.MODE_RECOVERY:
            # recovery.enabled by default: the law switched, the vehicle being righted
            assert message.reason == FlightMode.REASON_LAW_SWITCHED
            assert message.failed_motor == 2
            assert list(message.motors_off) == [False, True, False, True]
            assert to_nanoseconds(message.transition_stamp) == detected_ns + PERIOD_NS
        else:
            assert message.mode == FlightMode.MODE_EMERGENCY_LANDING, stamp
            assert message.reason == FlightMode.REASON_RECOVERED
            assert list(message.motors_off) == [False, True, False, True]
    assert max(by_stamp) > detected_ns + PERIOD_NS


def test_mode_manager_inject_fault_service_accepts_motor_3_and_refuses_motor_7():
    with mode_manager() as process, ros_after(process) as ros:
        modes = ros.collect(FlightMode, topics.FLIGHT_MODE, topics.QOS_LATCHED_STREAM)
        faults = ros.collect(MotorFault, topics.FAULT_INJECTED, topics.QOS_LATCHED_LIST)
        client = ros.node.create_client(InjectFault, topics.INJECT_FAULT_SERVICE)
        refused = ros.call(client, InjectFault.Request(motor=7, effectiveness=0.0, delay=0.05),
                           processes=[process])
        accepted = ros.call(client, InjectFault.Request(motor=3, effectiveness=0.0,
                                                        delay=0.05), processes=[process])
        ros.wait_for_publishers(faults.subscription, processes=[process])
        feed_odometry(ros, process, modes, 12, lookahead=2)
        code = process.stop()
    process.assert_exit(0, code)
    assert not refused.accepted
    assert 'motor must be an integer in [1, 4], got 7' in refused.message
    assert accepted.accepted, accepted.message
    assert 'accepted: motor 3' in accepted.message
    # Sim time is 0 (no /clock): onset 0.05 s, released at 0.04 s, detected at 0.06 s.
    assert [(f.motor, to_nanoseconds(f.onset)) for f in faults] == [(3, 5 * PERIOD_NS)]
    detected = [m for m in modes if m.mode == FlightMode.MODE_FAILURE_DETECTED]
    assert stamps_ns(detected) == [6 * PERIOD_NS] and detected[0].failed_motor == 3
    assert list(modes[-1].motors_off) == [True, False, True, False]


def test_mode_manager_disarm_service_disarms_at_once_and_refuses_a_repeat():
    with mode_manager() as process, ros_after(process) as ros:
        modes = ros.collect(FlightMode, topics.FLIGHT_MODE, topics.QOS_LATCHED_STREAM)
        client = ros.node.create_client(Disarm, topics.DISARM_SERVICE)
        feed_odometry(ros, process, modes, 5, lookahead=2)
        first = ros.call(client, Disarm.Request(), processes=[process])
        again = ros.call(client, Disarm.Request(), processes=[process])
        feed_odometry(ros, process, modes, 10, lookahead=2)
        code = process.stop()
    process.assert_exit(0, code)
    assert first.accepted and first.message == 'accepted: DISARMED from NOMINAL'
    assert not again.accepted and 'already DISARMED' in again.message
    disarmed = [m for m in modes if m.mode == FlightMode.MODE_DISARMED]
    assert disarmed and disarmed[0].reason == FlightMode.REASON_OPERATOR
    assert all(m.mode == FlightMode.MODE_DISARMED for m in modes[modes.index(disarmed[0]):])
    assert list(disarmed[0].motors_off) == [True] * 4


@pytest.mark.parametrize('parameters, named', [
    ({'faults.motors': [7]}, "parameter 'faults.motors'"),
    ({'start_mode': 'cruise'}, "parameter 'start_mode'"),
    ({'faults.motors': [2, 3], 'faults.effectiveness': [0.0], 'faults.onset_time_s': [1.0]},
     "parameters 'faults.motors', 'faults.effectiveness', 'faults.onset_time_s'"),
])
def test_mode_manager_bad_parameter_exits_2_naming_it(parameters, named):
    with mode_manager(**parameters) as process:
        code = process.wait_exit(20.0)
    process.assert_exit(2, code)
    assert f'[FATAL] invalid configuration: {named}' in process.stderr()


def _send_odometry(node: ModeManagerNode, k: int) -> None:
    zero = (0.0, 0.0, 0.0)
    node._on_odometry(odometry_message(k * PERIOD_NS, (0.0, 0.0, 1.5), zero,
                                       (1.0, 0.0, 0.0, 0.0), zero))


def _capture_heartbeats(node: ModeManagerNode) -> list[FlightModeSample]:
    """What the node publishes (CDR bytes), read back, instead of publishing it."""
    published: list[FlightModeSample] = []
    node._mode_pub.publish = lambda data: published.append(flight_mode_sample(data))
    return published


def _heartbeat_periods(published: list[FlightModeSample]) -> list[int]:
    return [m.stamp_ns // PERIOD_NS for m in published]


def test_every_period_gets_its_heartbeat_when_an_odometry_never_comes():
    """Heartbeats are stamped two periods ahead of the odometry they are decided on. If one
    odometry never arrives, the next one fills the skipped stamp (stepped without odometry)
    and says so, instead of leaving the controller waiting for it."""
    with in_process_node(ModeManagerNode, use_sim_time=True) as node:
        published = _capture_heartbeats(node)
        for k in (0, 1, 3, 4):  # the odometry of t = 20 ms never comes
            _send_odometry(node, k)
        assert _heartbeat_periods(published) == [0, 1, 2, 3, 4, 5, 6], 'one per period'
        assert node.skipped_heartbeats == 1
        assert {m.mode for m in published} == {FlightMode.MODE_NOMINAL}


def test_the_real_time_timer_does_not_overtake_queued_odometry():
    """Lock-step: the sim time may be one period past the last heartbeat while the odometry
    that the next heartbeat is owed on is still queued. The stale-odometry timer must not
    publish ahead of it (that heartbeat would then be lost); two periods late, it steps every
    owed stamp without odometry."""
    with in_process_node(ModeManagerNode, use_sim_time=True) as node:
        published = _capture_heartbeats(node)

        def clock(k: int) -> None:
            node.get_clock().set_ros_time_override(Time(nanoseconds=k * PERIOD_NS))
            node._on_timer()

        _send_odometry(node, 0)  # heartbeats 0, 1, 2
        _send_odometry(node, 1)  # 3
        clock(4)  # the simulator is one period past the last heartbeat (as lock-step can)
        assert _heartbeat_periods(published) == [0, 1, 2, 3], 'published ahead of odometry'
        _send_odometry(node, 2)  # 4, from its own odometry
        assert _heartbeat_periods(published) == [0, 1, 2, 3, 4]
        assert node.skipped_heartbeats == 0
        clock(6)  # two periods past: odometry has stopped (real time)
        assert _heartbeat_periods(published) == [0, 1, 2, 3, 4, 5, 6, 7]


def test_heartbeats_go_on_when_odometry_stops_in_real_time():
    """Real time: /clock runs on, odometry stops. The timer (polled on the wall clock, decided
    in sim time) steps every owed stamp once the sim time is two periods past the last
    heartbeat, and not before."""
    from rosgraph_msgs.msg import Clock

    with mode_manager(lookahead_periods=2) as process, ros_after(process) as ros:
        modes = ros.collect(FlightMode, topics.FLIGHT_MODE, topics.QOS_LATCHED_STREAM)
        ros.wait_for_publishers(modes.subscription, processes=[process])
        clock = ros.node.create_publisher(Clock, topics.CLOCK, topics.QOS_CLOCK)
        ros.wait_for_subscribers(clock, processes=[process])
        clock.publish(Clock(clock=from_nanoseconds(0)))
        feed_odometry(ros, process, modes, 1, 2)  # heartbeats 0, 1, 2
        clock.publish(Clock(clock=from_nanoseconds(3 * PERIOD_NS)))  # one past: not yet
        ros.observe(0.3)
        assert stamps_ns(modes) == [k * PERIOD_NS for k in range(3)]
        clock.publish(Clock(clock=from_nanoseconds(4 * PERIOD_NS)))  # two past
        ros.wait_for(lambda: len(modes) >= 6, 10.0, 'the owed heartbeats', [process])
        code = process.stop()
    process.assert_exit(0, code)
    assert stamps_ns(modes) == [k * PERIOD_NS for k in range(6)]


def test_invalid_odometry_still_gets_its_heartbeat_but_undecodable_bytes_none():
    """NaN odometry has a stamp: its period is stepped (as a lost sample) and gets its
    heartbeat. Bytes that are not an Odometry have none: nothing is published for them."""
    with in_process_node(ModeManagerNode, use_sim_time=True) as node:
        published = _capture_heartbeats(node)
        _send_odometry(node, 0)  # heartbeats 0, 1, 2
        zero = (0.0, 0.0, 0.0)
        node._on_odometry(odometry_cdr(PERIOD_NS, (math.nan, 0.0, 1.5), zero,
                                       (1.0, 0.0, 0.0, 0.0), zero))  # 3
        assert _heartbeat_periods(published) == [0, 1, 2, 3]
        node._on_odometry(b'\x00\x01\x00\x00 not an odometry')
        assert _heartbeat_periods(published) == [0, 1, 2, 3], 'a heartbeat for garbage'
        _send_odometry(node, 2)  # 4
        assert _heartbeat_periods(published) == [0, 1, 2, 3, 4]
        assert node.skipped_heartbeats == 0


def _touchdown(stamp_ns: int) -> Touchdown:
    message = Touchdown(vertical_speed=4.4)
    message.header.stamp = from_nanoseconds(stamp_ns)
    return message


def test_a_touchdown_from_before_the_first_odometry_is_not_a_landing():
    """By hand, the latched touchdown of a vehicle that fell before this node started comes
    at once: it must not land (then disarm, or hold thrust in) the flight it supervises."""
    with in_process_node(ModeManagerNode, use_sim_time=True) as node:
        published = _capture_heartbeats(node)
        node._on_touchdown(_touchdown(45 * PERIOD_NS))  # before any odometry
        for k in range(100, 140):  # airborne at 1.5 m, from t = 1 s on
            node.get_clock().set_ros_time_override(Time(nanoseconds=k * PERIOD_NS))
            _send_odometry(node, k)
        node._on_touchdown(_touchdown(50 * PERIOD_NS))  # older than the first odometry
        for k in range(140, 150):
            node.get_clock().set_ros_time_override(Time(nanoseconds=k * PERIOD_NS))
            _send_odometry(node, k)
        assert {m.mode for m in published} == {FlightMode.MODE_NOMINAL}
        node._on_touchdown(_touchdown(150 * PERIOD_NS))  # a real one, in this flight
        node.get_clock().set_ros_time_override(Time(nanoseconds=150 * PERIOD_NS))
        _send_odometry(node, 150)
        assert published[-1].mode == FlightMode.MODE_LANDED


def test_a_contact_before_take_off_does_not_land_the_vehicle_once_airborne():
    """A contact while the vehicle rests on the ground (not yet airborne) is no landing; the
    node must not hand that latched contact to the core again once the vehicle flies (it
    would land it in the air, then disarm it)."""
    zero = (0.0, 0.0, 0.0)
    with in_process_node(ModeManagerNode, use_sim_time=True) as node:
        published = _capture_heartbeats(node)
        for k in range(100, 300):
            if k == 103:
                node._on_touchdown(_touchdown(102 * PERIOD_NS))
            z = min(1.5, 0.01 * max(0, k - 110))  # on the ground, then up at 1 m/s
            node.get_clock().set_ros_time_override(Time(nanoseconds=k * PERIOD_NS))
            node._on_odometry(odometry_message(k * PERIOD_NS, (0.0, 0.0, z), zero,
                                               (1.0, 0.0, 0.0, 0.0), zero))
        assert published and {m.mode for m in published} == {FlightMode.MODE_NOMINAL}


def test_a_future_or_far_past_odometry_steps_nothing():
    """Stamped 100 s ahead of the clock, at sec = 2^31-1 (with NaN too), or 50 s behind:
    refused, counted, no heartbeat; the next real sample gets its heartbeat."""
    with in_process_node(ModeManagerNode, use_sim_time=True) as node:
        published = _capture_heartbeats(node)
        zero, unit = (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0)
        node.get_clock().set_ros_time_override(Time(nanoseconds=60 * 10**9))
        _send_odometry(node, 6000)  # heartbeats 6000, 6001, 6002
        for stamp_ns, value in ((160 * 10**9, 1.5), ((2**31 - 1) * 10**9, 1.5),
                                ((2**31 - 1) * 10**9, math.nan), (10 * 10**9, 1.5)):
            node._on_odometry(odometry_cdr(stamp_ns, (0.0, 0.0, value), zero, unit, zero))
        assert node._stamps.refused == 4
        assert _heartbeat_periods(published) == [6000, 6001, 6002]
        node.get_clock().set_ros_time_override(Time(nanoseconds=6001 * PERIOD_NS))
        _send_odometry(node, 6001)
        assert _heartbeat_periods(published) == [6000, 6001, 6002, 6003]
        assert node.skipped_heartbeats == 0
