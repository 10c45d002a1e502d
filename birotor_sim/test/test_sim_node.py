"""The simulator node over real DDS: lock-step, real time, bad input, faults, exit codes.

Each test runs `simulator` as a subprocess (birotor_testing.NodeProcess) and talks to it
from a node of its own rclpy Context, created once the simulator is up (RosTestNode(after=...):
quick discovery); DDS stays on loopback and on the run's ROS_DOMAIN_ID.
Waits poll a condition with a timeout; the few fixed windows (`observe`) are the checks that
something does NOT happen (no step without a command), not synchronisation.
"""

import math
import signal
import time

from nav_msgs.msg import Odometry
import pytest
from rcl_interfaces.srv import SetParameters
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray, Int32

from birotor_msgs.msg import MotorFault
from birotor_msgs_py import topics
from birotor_msgs_py.conversions import rotor_speed_message
from birotor_node_kit.node_support import set_parameters_refusal, set_parameters_request
from birotor_node_kit.stamps import from_seconds, to_nanoseconds
from birotor_sim.vehicle import VehicleParams
from birotor_testing import NodeProcess, RosTestNode

PERIOD_NS = 10_000_000  # the default control_period_s, 10 ms
HOVER_RAD_S = VehicleParams().hover_rotor_speed_rad_s(4)
LOCKSTEP = {'lockstep': True, 'wait_for_subscribers': 1, 'lockstep_timeout_s': 30.0}
NO_STEP_WINDOW_S = 0.4  # 40 control periods of wall time at 1x: a wrong step would show


def simulator(parameters: dict, ros_arguments=()) -> NodeProcess:
    return NodeProcess('birotor_sim', 'simulator', parameters, ros_arguments)


def ros_after(*processes) -> RosTestNode:
    return RosTestNode('sim_node_test', after=processes)


def stamps_ns(messages) -> list[int]:
    return [to_nanoseconds(m.header.stamp) for m in messages]


def command_publisher(ros, namespace=''):
    return ros.node.create_publisher(Float64MultiArray,
                                     f'{namespace}/{topics.ROTOR_SPEEDS_COMMAND}'.lstrip('/'),
                                     topics.QOS_STREAM)


def step(ros, sim, publisher, odometry, speeds, count_after):
    """Send one command; wait until odometry holds count_after messages."""
    publisher.publish(rotor_speed_message(speeds))
    ros.wait_for(lambda: len(odometry) >= count_after, 10.0,
                 f'odometry message {count_after}', [sim])


def test_sim_lockstep_starts_when_subscribed_steps_per_command_and_holds():
    with simulator({**LOCKSTEP, 'wait_for_subscribers': 2}) as sim, ros_after(sim) as ros:
        clock = ros.collect(Clock, topics.CLOCK, topics.QOS_CLOCK)
        first = ros.collect(Odometry, topics.ODOMETRY, topics.QOS_STREAM)
        applied = ros.collect(Float64MultiArray, topics.ROTOR_SPEEDS_APPLIED,
                              topics.QOS_STREAM)
        for inbox in (clock, first, applied):
            ros.wait_for_publishers(inbox.subscription, processes=[sim])
        # One odometry subscriber of the two it waits for: nothing may be published yet.
        ros.observe(NO_STEP_WINDOW_S)
        assert (clock, first, applied) == ([], [], [])
        second = ros.collect(Odometry, topics.ODOMETRY, topics.QOS_STREAM)
        ros.wait_for(lambda: len(first) == 1 and len(second) == 1 and len(clock) == 1, 10.0,
                     'the state at t = 0', [sim])
        assert stamps_ns(first) == [0] and stamps_ns(second) == [0]
        assert to_nanoseconds(clock[0].clock) == 0

        publisher = command_publisher(ros)
        ros.wait_for_subscribers(publisher, processes=[sim])
        commands = ([HOVER_RAD_S] * 4, [HOVER_RAD_S + 1.0] * 4, [HOVER_RAD_S + 2.0] * 4)
        for k, speeds in enumerate(commands, start=1):
            step(ros, sim, publisher, first, speeds, k + 1)
        ros.observe(NO_STEP_WINDOW_S)  # no command: the simulator holds

        expected = [k * PERIOD_NS for k in range(len(commands) + 1)]
        assert stamps_ns(first) == expected
        ros.wait_for(lambda: len(second) == len(expected), 5.0, 'the same on the 2nd reader')
        assert stamps_ns(second) == expected
        assert [to_nanoseconds(c.clock) for c in clock] == expected
        assert [list(a.data) for a in applied] == [[0.0] * 4] + [list(c) for c in commands]
        assert first[0].header.frame_id == topics.WORLD_FRAME
        assert first[0].child_frame_id == topics.BODY_FRAME
        assert first[0].pose.pose.position.z == 1.0  # initial.position_m default
        sim.assert_exit(0, sim.stop())


def test_sim_started_paused_holds_until_released_and_refuses_a_pause_once_running():
    # The launcher's start gate: matched and past its settle time, the paused simulator still
    # publishes nothing; paused := false (SetParameters, as `ros2 param set` sends it)
    # starts it; pausing it once it runs is refused with the reason, and it keeps stepping.
    with simulator({**LOCKSTEP, 'paused': True}) as sim, ros_after(sim) as ros:
        sim.wait_for_output("and for 'paused' to be set to false")
        odometry = ros.collect(Odometry, topics.ODOMETRY, topics.QOS_STREAM)
        ros.wait_for_publishers(odometry.subscription, processes=[sim])
        ros.observe(NO_STEP_WINDOW_S + 0.5)  # startup_settle_s is 0.5 s
        assert odometry == []
        client = ros.node.create_client(SetParameters, '/simulator/set_parameters')
        release = ros.call(client, set_parameters_request({'paused': False}), processes=[sim])
        assert set_parameters_refusal(release) is None
        ros.wait_for(lambda: len(odometry) == 1, 10.0, 'the state at t = 0', [sim])
        assert stamps_ns(odometry) == [0]

        refusal = set_parameters_refusal(
            ros.call(client, set_parameters_request({'paused': True}), processes=[sim]))
        assert refusal is not None and 'pausing it is not supported' in refusal
        publisher = command_publisher(ros)
        ros.wait_for_subscribers(publisher, processes=[sim])
        step(ros, sim, publisher, odometry, [HOVER_RAD_S] * 4, 2)
        assert stamps_ns(odometry) == [0, PERIOD_NS]
        sim.assert_exit(0, sim.stop())


BAD_COMMANDS = {
    'wrong_length': ([400.0, 400.0, 400.0], 'need 4 values'),
    'nan': ([400.0, math.nan, 400.0, 400.0], 'not finite'),
    'inf': ([400.0, 400.0, math.inf, 400.0], 'not finite'),
    'negative': ([400.0, 400.0, 400.0, -1.0], 'negative rotor speed'),
    'not_cdr': (b'\x00\x01\x00\x00\xff\xff\xff\x7f', 'rotor speeds'),  # raw bytes
}


def test_sim_lockstep_rejects_bad_commands_without_a_step():
    with simulator(LOCKSTEP) as sim, ros_after(sim) as ros:
        odometry = ros.collect(Odometry, topics.ODOMETRY, topics.QOS_STREAM)
        applied = ros.collect(Float64MultiArray, topics.ROTOR_SPEEDS_APPLIED,
                              topics.QOS_STREAM)
        ros.wait_for(lambda: len(odometry) == 1 and len(applied) == 1, 10.0, 'state at t = 0',
                     [sim])
        publisher = command_publisher(ros)
        ros.wait_for_subscribers(publisher, processes=[sim])
        valid = [[HOVER_RAD_S + k, HOVER_RAD_S, HOVER_RAD_S + k, HOVER_RAD_S]
                 for k in range(len(BAD_COMMANDS) + 1)]
        step(ros, sim, publisher, odometry, valid[0], 2)
        for k, (values, _) in enumerate(BAD_COMMANDS.values(), start=1):
            publisher.publish(values if isinstance(values, bytes)
                              else Float64MultiArray(data=values))
            # Same topic, same writer: the bad command is handled before this valid one, so a
            # step made on the bad command would show as a repeat of the previous speeds.
            publisher.publish(rotor_speed_message(valid[k]))
            ros.wait_for(lambda k=k: applied and list(applied[-1].data) == valid[k], 10.0,
                         f'valid command {k} applied', [sim])
        ros.wait_for(lambda: len(odometry) == len(applied), 5.0, 'odometry of every step')
        assert [list(a.data) for a in applied] == [[0.0] * 4] + valid
        assert stamps_ns(odometry) == [k * PERIOD_NS for k in range(len(valid) + 1)]
        # The log is throttled to a line a second: the first rejection (wrong length) shows.
        ros.wait_for(lambda: 'rotor command rejected' in sim.stderr(), 5.0, 'the log', [sim])
        log = sim.stderr()
        assert 'need 4 values' in log and 'keeping the last valid one' in log, log
        sim.assert_exit(0, sim.stop())


def test_sim_real_time_keeps_the_last_valid_command():
    with simulator({'ground_enabled': False}) as sim, ros_after(sim) as ros:
        applied = ros.collect(Float64MultiArray, topics.ROTOR_SPEEDS_APPLIED,
                              topics.QOS_STREAM)
        ros.wait_for_publishers(applied.subscription, processes=[sim])
        publisher = command_publisher(ros)
        ros.wait_for_subscribers(publisher, processes=[sim])
        first, second = [500.0, 510.0, 520.0, 530.0], [450.0] * 4
        publisher.publish(rotor_speed_message(first))
        ros.wait_for(lambda: any(list(a.data) == first for a in applied), 10.0,
                     'the first command applied', [sim])
        for values, _ in BAD_COMMANDS.values():
            publisher.publish(values if isinstance(values, bytes)
                              else Float64MultiArray(data=values))
        ros.wait_for(lambda: 'rotor command rejected' in sim.stderr(), 10.0,
                     'the rejection in the log', [sim])
        count = len(applied)
        ros.wait_for(lambda: len(applied) >= count + 5, 10.0, 'five more periods', [sim])
        publisher.publish(rotor_speed_message(second))
        ros.wait_for(lambda: list(applied[-1].data) == second, 10.0,
                     'the second command applied', [sim])
        sequence = [list(a.data) for a in applied]
        start, end = sequence.index(first), sequence.index(second)
        assert all(v == [0.0] * 4 for v in sequence[:start])
        assert end - start >= 5
        assert all(v == first for v in sequence[start:end]), sequence[start:end]
        assert all(v == second for v in sequence[end:])
        sim.assert_exit(0, sim.stop())


@pytest.mark.parametrize('period_s', [0.02])
def test_sim_real_time_publishes_odometry_at_the_configured_period(period_s):
    parameters = {'control_period_s': period_s, 'real_time_factor': 2.0,
                  'wait_for_subscribers': 1, 'ground_enabled': False,
                  'hold_until_commanded': False}  # falls from t = 0, with no command
    with simulator(parameters) as sim, ros_after(sim) as ros:
        truth = ros.collect(Odometry, topics.ODOMETRY_GROUND_TRUTH, topics.QOS_STREAM)
        ros.wait_for_publishers(truth.subscription, processes=[sim])
        odometry = ros.collect(Odometry, topics.ODOMETRY, topics.QOS_STREAM)  # starts it
        ros.wait_for(lambda: len(odometry) >= 30 and len(truth) >= 30, 20.0,
                     '30 odometry messages', [sim])
        sim.assert_exit(0, sim.stop())
    period_ns = round(period_s * 1e9)
    got = stamps_ns(odometry[:30])
    assert got == [k * period_ns for k in range(30)]
    # The ground truth may have matched a little later than odometry (the start condition).
    truth_ns = stamps_ns(truth)
    steps = [b - a for a, b in zip(truth_ns, truth_ns[1:], strict=False)]
    assert steps == [period_ns] * (len(truth_ns) - 1)
    assert set(truth_ns[:10]) <= set(stamps_ns(odometry))
    # Without a command the vehicle falls freely: z(t) = 1 - g t^2 / 2 (ground off).
    t = got[-1] * 1e-9
    assert odometry[29].pose.pose.position.z == pytest.approx(1.0 - 9.81 * t * t / 2, abs=1e-6)


def test_sim_real_time_holds_the_vehicle_until_a_command_drives_a_rotor():
    """By hand the simulator starts first: the time runs, the vehicle stays at its initial
    state (no fall, no touchdown) through zero commands, and flies from the first command
    that drives a rotor (here too weak to hover: it sinks)."""
    parameters = {'real_time_factor': 2.0, 'wait_for_subscribers': 1, 'ground_enabled': False}
    with simulator(parameters) as sim, ros_after(sim) as ros:
        publisher = command_publisher(ros)
        odometry = ros.collect(Odometry, topics.ODOMETRY, topics.QOS_STREAM)
        ros.wait_for_subscribers(publisher, processes=[sim])
        ros.wait_for(lambda: len(odometry) >= 20, 20.0, '20 odometry messages', [sim])
        publisher.publish(rotor_speed_message([0.0] * 4))
        held = len(odometry)
        ros.wait_for(lambda: len(odometry) >= held + 20, 20.0, '20 more', [sim])
        publisher.publish(rotor_speed_message([0.5 * HOVER_RAD_S] * 4))
        released = len(odometry)
        ros.wait_for(lambda: len(odometry) >= released + 30, 20.0, '30 more', [sim])
        sim.assert_exit(0, sim.stop())
    assert stamps_ns(odometry[:held + 20]) == [k * PERIOD_NS for k in range(held + 20)]
    assert {m.pose.pose.position.z for m in odometry[:held + 20]} == {1.0}
    assert odometry[-1].pose.pose.position.z < 1.0 - 1e-3
    assert 'the simulation runs' in sim.stderr() and 'touchdown' not in sim.stderr()


def faulty_and_control(ros, faulty, control) -> dict:
    """name -> (process, odometry inbox, command publisher) of two simulators namespaced
    /faulty and /control, once both have published their state at t = 0."""
    runs = {}
    for name, sim in (('faulty', faulty), ('control', control)):
        runs[name] = (sim, ros.collect(Odometry, f'/{name}/{topics.ODOMETRY}',
                                       topics.QOS_STREAM), command_publisher(ros, name))
    for sim, odometry, publisher in runs.values():
        ros.wait_for(lambda odometry=odometry: len(odometry) == 1, 10.0, 'state at t = 0',
                     [sim])
        ros.wait_for_subscribers(publisher, processes=[sim])
    return runs


def test_sim_motor_fault_message_is_applied_from_its_onset():
    """Two simulators, hover command: motor 2 at effectiveness 0 from 0.05 s vs a control."""
    onset_s, steps = 0.05, 15
    runs = {}
    faulty = simulator(LOCKSTEP, ['-r', '__ns:=/faulty'])
    control = simulator(LOCKSTEP, ['-r', '__ns:=/control'])
    with faulty, control, ros_after(faulty, control) as ros:
        fault = MotorFault(motor=2, effectiveness=0.0, onset=from_seconds(onset_s))
        fault_publisher = ros.node.create_publisher(
            MotorFault, f'/faulty/{topics.FAULT_INJECTED}', topics.QOS_LATCHED_LIST)
        fault_publisher.publish(fault)
        ros.wait_for(lambda: 'motor 2 fault: effectiveness 0 from t = 0.050 s'
                     in faulty.stderr(), 10.0, 'the fault in the log', [faulty, control])
        runs.update(faulty_and_control(ros, faulty, control))
        for k in range(1, steps + 1):
            for sim, odometry, publisher in runs.values():
                step(ros, sim, publisher, odometry, [HOVER_RAD_S] * 4, k + 1)
        for sim, _, _ in runs.values():
            sim.assert_exit(0, sim.stop())
    onset_index = round(onset_s * 1e9 / PERIOD_NS)
    got, ref = runs['faulty'][1], runs['control'][1]
    assert stamps_ns(got) == stamps_ns(ref) == [k * PERIOD_NS for k in range(steps + 1)]
    for k, (a, b) in enumerate(zip(got, ref, strict=True)):
        if k <= onset_index:  # identical up to the onset
            assert a.pose == b.pose and a.twist == b.twist, f'differs before the onset, k={k}'
    # The control hovers exactly: thrust m g, torques balanced.
    assert ref[-1].pose.pose.position.z == pytest.approx(1.0, abs=1e-9)
    assert abs(ref[-1].twist.twist.angular.x) < 1e-9 and abs(ref[-1].twist.twist.angular.z) < 1e-9
    # Motor 2 (left, +y, clockwise) lost: it sinks (3/4 of the thrust), rolls left side down
    # (tau_x = l rho (w2^2 - w4^2) < 0) and yaws negative (tau_z = -c w^2).
    end = got[-1]
    assert end.pose.pose.position.z < 1.0 - 0.005
    assert end.twist.twist.angular.x < -5.0
    assert end.twist.twist.angular.z < -0.5


def test_sim_motor_failure_trigger_fails_the_motor_at_once_and_0_restores_it():
    """motor_failure/motor_number (PX4-Gazebo style): 2 -> motor 2 lost from the current step,
    unannounced; 0 restores it; out-of-range numbers are refused with a clear line. What it
    applied is published on fault/triggered (the ground truth a recorded run is scored on)."""
    trigger_step, steps = 5, 15
    runs = {}
    faulty = simulator(LOCKSTEP, ['-r', '__ns:=/faulty'])
    control = simulator(LOCKSTEP, ['-r', '__ns:=/control'])
    with faulty, control, ros_after(faulty, control) as ros:
        trigger = ros.node.create_publisher(Int32, f'/faulty/{topics.MOTOR_FAILURE}',
                                            topics.QOS_COMMAND)
        applied = ros.collect(MotorFault, f'/faulty/{topics.FAULT_TRIGGERED}',
                              topics.QOS_LATCHED_LIST)
        ros.wait_for_subscribers(trigger, processes=[faulty])
        ros.wait_for_publishers(applied.subscription, processes=[faulty])
        runs.update(faulty_and_control(ros, faulty, control))
        trigger.publish(Int32(data=7))
        ros.wait_for(lambda: 'motor_failure/motor_number 7 ignored' in faulty.stderr(), 10.0,
                     'the refusal of motor 7', [faulty])
        for k in range(1, steps + 1):
            if k == trigger_step:
                trigger.publish(Int32(data=2))
                ros.wait_for(lambda: 'motor 2 propeller lost at t = 0.040 s' in faulty.stderr(),
                             10.0, 'the failure in the log', [faulty])
            for sim, odometry, publisher in runs.values():
                step(ros, sim, publisher, odometry, [HOVER_RAD_S] * 4, k + 1)
        trigger.publish(Int32(data=0))
        ros.wait_for(lambda: 'motor 2 restored at t = 0.150 s' in faulty.stderr(), 10.0,
                     'the restore in the log', [faulty])
        ros.wait_for(lambda: len(applied) == 2, 10.0, 'fault/triggered twice', [faulty])
        assert [(m.motor, m.effectiveness, to_nanoseconds(m.onset)) for m in applied] == [
            (2, 0.0, 40_000_000), (2, 1.0, 150_000_000)]
        for sim, _, _ in runs.values():
            sim.assert_exit(0, sim.stop())
    got, ref = runs['faulty'][1], runs['control'][1]
    onset_index = trigger_step - 1  # published after the state of step 4 (t = 0.04 s)
    for k, (a, b) in enumerate(zip(got, ref, strict=True)):
        if k <= onset_index:
            assert a.pose == b.pose and a.twist == b.twist, f'differs before the trigger, k={k}'
    assert got[onset_index + 1].twist.twist.angular.x < ref[onset_index + 1].twist.twist.angular.x
    end = got[-1]  # as the announced fault: sinks, rolls left side down, yaws negative
    assert end.pose.pose.position.z < ref[-1].pose.pose.position.z - 0.002
    assert end.twist.twist.angular.x < -3.0
    assert end.twist.twist.angular.z < -0.3


def test_sim_lockstep_real_time_factor_paces_the_steps():
    """lockstep_real_time_factor 0.5: 20 steps (0.2 s of sim time) take >= 0.4 s of wall."""
    steps = 20
    with simulator({**LOCKSTEP, 'lockstep_real_time_factor': 0.5}) as sim, \
            ros_after(sim) as ros:
        odometry = ros.collect(Odometry, topics.ODOMETRY, topics.QOS_STREAM)
        ros.wait_for(lambda: len(odometry) == 1, 10.0, 'state at t = 0', [sim])
        publisher = command_publisher(ros)
        ros.wait_for_subscribers(publisher, processes=[sim])
        started = time.monotonic()
        for k in range(1, steps + 1):
            step(ros, sim, publisher, odometry, [HOVER_RAD_S] * 4, k + 1)
        elapsed = time.monotonic() - started
        sim.assert_exit(0, sim.stop())
    assert stamps_ns(odometry) == [k * PERIOD_NS for k in range(steps + 1)]
    assert elapsed >= steps * PERIOD_NS * 1e-9 / 0.5 - 0.02


def test_sim_lockstep_timeout_exits_3_with_a_fatal_line():
    with simulator({**LOCKSTEP, 'lockstep_timeout_s': 0.5}) as sim, ros_after(sim) as ros:
        odometry = ros.collect(Odometry, topics.ODOMETRY, topics.QOS_STREAM)
        ros.wait_for(lambda: len(odometry) == 1, 10.0, 'state at t = 0', [sim])
        publisher = command_publisher(ros)
        ros.wait_for_subscribers(publisher, processes=[sim])
        for k in (2, 3):
            step(ros, sim, publisher, odometry, [HOVER_RAD_S] * 4, k)
        code = sim.wait_exit(10.0)
        sim.assert_exit(3, code)
        assert ('[FATAL] lock-step: no rotor command for step t = 0.020 s within 0.5 s'
                in sim.stderr())


@pytest.mark.parametrize('parameters, named', [
    ({'physics_dt_s': -1.0}, "parameter 'physics_dt_s'"),
    ({'gyroscopic_model': 'foo'}, "parameter 'gyroscopic_model'"),
    ({'physics_dt_s': 0.003}, "parameter 'control_period_s'"),
])
def test_sim_bad_parameter_exits_2_naming_it(parameters, named):
    with simulator(parameters) as sim:
        code = sim.wait_exit(20.0)
        sim.assert_exit(2, code)
        assert f'[FATAL] invalid configuration: {named}' in sim.stderr()


@pytest.mark.parametrize('signal_number, lockstep', [
    (signal.SIGINT, False), (signal.SIGTERM, False), (signal.SIGTERM, True)])
def test_sim_signal_ends_it_quietly(signal_number, lockstep):
    # Real time at 50x: the signal lands while a callback publishes (rclpy shuts the context
    # down from its signal handler); lock-step: while it waits for the command of t = 0.
    parameters = {'lockstep': lockstep, 'wait_for_subscribers': 1, 'real_time_factor': 50.0,
                  'ground_enabled': False}
    with simulator(parameters) as sim, ros_after(sim) as ros:
        odometry = ros.collect(Odometry, topics.ODOMETRY, topics.QOS_STREAM)
        ros.wait_for(lambda: len(odometry) >= (1 if lockstep else 50), 10.0, 'odometry', [sim])
        sim.assert_exit(0, sim.stop(signal_number))
    assert '[FATAL]' not in sim.stderr()


def test_markers_are_built_once_then_restamped_and_recoloured():
    """The vehicle markers keep their geometry; each publication restamps them and colours
    the rotors: running green, off grey, failed red (motor 2 failed, motor 3 stopped)."""
    import dataclasses

    import numpy as np

    from birotor_sim.sim_node import _MOTOR_COLOURS, SimulatorNode
    from birotor_testing import in_process_node

    with in_process_node(SimulatorNode, lockstep=True) as node:
        truth = node._sim.truth()
        spinning = dataclasses.replace(truth, rotor_speeds_rad_s=np.full(4, 500.0))
        first = node._vehicle_markers(spinning, from_seconds(1.0))
        geometry = [(m.ns, m.id, m.type, m.pose.position, list(m.points), m.text)
                    for m in first.markers]
        assert [m.color for m in first.markers[1::3]] == [_MOTOR_COLOURS['running']] * 4
        node._faulted_motors.add(2)
        node._sim.effectiveness = lambda: np.array([1.0, 0.0, 1.0, 1.0])
        stopped = dataclasses.replace(truth, rotor_speeds_rad_s=np.array([500.0, 0.0, 0.0,
                                                                          500.0]))
        second = node._vehicle_markers(stopped, from_seconds(2.5))
        assert [(m.ns, m.id, m.type, m.pose.position, list(m.points), m.text)
                for m in second.markers] == geometry
        assert {to_nanoseconds(m.header.stamp) for m in second.markers} == {2_500_000_000}
        assert [m.color for m in second.markers[1::3]] == [
            _MOTOR_COLOURS[s] for s in ('running', 'failed', 'off', 'running')]
        assert {m.header.frame_id for m in second.markers} == {topics.BODY_FRAME}
