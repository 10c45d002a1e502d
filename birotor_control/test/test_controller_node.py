"""The controller node over real DDS: one command per odometry, input sync, bad input, modes.

`controller` runs as a subprocess with use_sim_time (as the launcher runs it) and no /clock, so
its sim-time stale-odometry timer stays quiet and every output comes from an input of the
test. The test node publishes odometry, setpoints and flight modes and reads the commands and
ControllerState. Waits poll a condition with a timeout; the `observe` windows check that no
command comes while the node must wait.
"""

import math

from nav_msgs.msg import Odometry
import pytest
from rclpy.time import Time
from std_msgs.msg import Float64MultiArray

from birotor_control.controller_node import ControllerNode
from birotor_control.params import ModelParams
from birotor_msgs.msg import ControllerState, FlightMode, TrajectorySetpoint
from birotor_msgs_py import topics
from birotor_msgs_py.conversions import odometry_cdr, odometry_message, setpoint_message
from birotor_node_kit.executor import PASSIVE_ATTRIBUTE
from birotor_node_kit.stamps import from_nanoseconds, to_nanoseconds
from birotor_testing import NodeProcess, RosTestNode, in_process_node

PERIOD_NS = 10_000_000
MODEL = ModelParams()
HOVER_RAD_S = math.sqrt(MODEL.mass_kg * MODEL.gravity_mps2 / (4 * MODEL.thrust_coefficient))
HOVER_POINT = (0.0, 0.0, 1.0)
NO_OUTPUT_WINDOW_S = 0.3
EXACT = {'input_sync': 'exact', 'input_sync_timeout_s': 30.0}  # no fallback in a test


class Graph:
    """The test's side of the controller: publishers of its inputs, inboxes of its outputs."""

    def __init__(self, ros: RosTestNode, process: NodeProcess) -> None:
        self.ros, self.process = ros, process
        node = ros.node
        self.odometry = node.create_publisher(Odometry, topics.ODOMETRY, topics.QOS_STREAM)
        self.setpoint = node.create_publisher(TrajectorySetpoint, topics.TRAJECTORY_SETPOINT,
                                              topics.QOS_STREAM)
        self.mode = node.create_publisher(FlightMode, topics.FLIGHT_MODE,
                                          topics.QOS_LATCHED_STREAM)
        self.commands = ros.collect(Float64MultiArray, topics.ROTOR_SPEEDS_COMMAND,
                                    topics.QOS_STREAM)
        self.states = ros.collect(ControllerState, topics.CONTROLLER_STATE, topics.QOS_STREAM)
        for publisher in (self.odometry, self.setpoint, self.mode):
            ros.wait_for_subscribers(publisher, processes=[process])
        for inbox in (self.commands, self.states):
            ros.wait_for_publishers(inbox.subscription, processes=[process])

    def send_mode(self, k: int, mode: int, failed_motor: int = 0,
                  motors_off=(False,) * 4) -> None:
        message = FlightMode(mode=mode, failed_motor=failed_motor, motors_off=list(motors_off))
        message.header.stamp = from_nanoseconds(k * PERIOD_NS)
        self.mode.publish(message)

    def send_setpoint(self, k: int, position=HOVER_POINT) -> None:
        zero = (0.0, 0.0, 0.0)
        self.setpoint.publish(setpoint_message(k * PERIOD_NS, position, zero, zero, zero, zero,
                                               0.0, 0, 1))

    def send_odometry(self, k: int, position=HOVER_POINT) -> None:
        zero = (0.0, 0.0, 0.0)
        self.odometry.publish(odometry_message(k * PERIOD_NS, position, zero,
                                               (1.0, 0.0, 0.0, 0.0), zero))

    def wait_for_states(self, count: int) -> None:
        self.ros.wait_for(lambda: len(self.states) >= count and len(self.commands) >= count,
                          10.0, f'{count} commands and states', [self.process])

    def step(self, k: int, mode: int = FlightMode.MODE_NOMINAL, **mode_fields) -> None:
        """Inputs stamped k, then wait for the output of that step."""
        self.send_mode(k, mode, **mode_fields)
        self.send_setpoint(k)
        self.send_odometry(k)
        self.wait_for_states(len(self.states) + 1)


def controller(**parameters) -> NodeProcess:
    return NodeProcess('birotor_control', 'controller', {'use_sim_time': True, **parameters})


def ros_after(process: NodeProcess) -> RosTestNode:
    """The test's node, joining once the node under test is up (quick discovery)."""
    return RosTestNode('controller_node_test', after=[process])


def stamps_ns(messages) -> list[int]:
    return [to_nanoseconds(m.header.stamp) for m in messages]


@pytest.mark.parametrize('input_sync', ['latest', 'exact'])
def test_controller_publishes_one_command_and_state_per_odometry(input_sync):
    steps = 10
    process = controller(input_sync=input_sync, input_sync_timeout_s=30.0)
    with process, ros_after(process) as ros:
        graph = Graph(ros, process)
        for k in range(steps):
            graph.step(k)
        code = process.stop()
    process.assert_exit(0, code)
    assert stamps_ns(graph.states) == [k * PERIOD_NS for k in range(steps)]
    assert len(graph.commands) == steps
    # 'latest' may run step 0 before its setpoint and mode arrive (other topics); from step 1
    # on, those of the step before are known at the latest. 'exact' waits for them.
    checked = slice(0 if input_sync == 'exact' else 1, None)
    for command, state in list(zip(graph.commands, graph.states, strict=True))[checked]:
        assert len(command.data) == 4
        assert state.input_status == ControllerState.INPUT_OK
        assert state.law == ControllerState.LAW_NOMINAL
        # At rest on the setpoint the four-rotor law commands hover on every rotor.
        assert list(command.data) == pytest.approx([HOVER_RAD_S] * 4, rel=0.02)
        assert list(state.rotor_speed_command) == list(command.data)
        assert state.position_error_norm == pytest.approx(0.0, abs=1e-12)
    assert 'no setpoint/mode stamped' not in process.stderr()


def test_controller_exact_sync_waits_for_setpoint_and_mode_of_the_step():
    with controller(**EXACT) as process, ros_after(process) as ros:
        graph = Graph(ros, process)
        graph.step(0, FlightMode.MODE_DISARMED)
        assert list(graph.commands[0].data) == [0.0] * 4
        graph.send_odometry(1)
        ros.observe(NO_OUTPUT_WINDOW_S)
        assert len(graph.states) == 1, 'stepped without the setpoint and mode of t = 10 ms'
        graph.send_setpoint(1, position=(0.0, 0.0, 2.0))  # 1 m above: a visible error
        ros.observe(NO_OUTPUT_WINDOW_S)
        assert len(graph.states) == 1, 'stepped without the mode of t = 10 ms'
        graph.send_mode(1, FlightMode.MODE_NOMINAL)
        graph.wait_for_states(2)
        code = process.stop()
    process.assert_exit(0, code)
    state = graph.states[1]
    assert to_nanoseconds(state.header.stamp) == PERIOD_NS
    assert state.law == ControllerState.LAW_NOMINAL  # mode of step 1, not the DISARMED of 0
    assert state.position_error.z == pytest.approx(1.0)  # setpoint of step 1
    assert state.input_status == ControllerState.INPUT_OK
    assert min(graph.commands[1].data) > HOVER_RAD_S  # climbing to the setpoint
    assert 'no setpoint/mode stamped' not in process.stderr()


def test_controller_rejects_bad_odometry_and_holds_the_last_command():
    with controller() as process, ros_after(process) as ros:
        graph = Graph(ros, process)
        for k in range(3):
            graph.step(k)
        graph.send_setpoint(3)
        graph.send_mode(3, FlightMode.MODE_NOMINAL)
        graph.send_odometry(3, position=(math.nan, 0.0, 1.0))
        graph.wait_for_states(4)
        graph.odometry.publish(b'\x00\x01\x00\x00 not an odometry')  # bytes, no stamp
        graph.step(4)  # valid again
        graph.send_odometry(5, position=(3.0, 0.0, 1.0))  # a 3 m jump in one period
        graph.wait_for_states(6)
        code = process.stop()
    process.assert_exit(0, code)
    assert stamps_ns(graph.states) == [k * PERIOD_NS for k in range(6)]
    statuses = [s.input_status for s in graph.states]
    invalid, ok = ControllerState.INPUT_ODOMETRY_INVALID, ControllerState.INPUT_OK
    assert statuses[1:] == [ok, ok, invalid, ok, invalid]
    commands = [list(c.data) for c in graph.commands]
    assert commands[3] == commands[2], 'the NaN step did not hold the last command'
    assert commands[5] == commands[4], 'the jump step did not hold the last command'
    assert all(math.isfinite(v) for c in commands for v in c)
    log = process.stderr()
    assert 'odometry rejected (1 so far)' in log and 'non-finite' in log
    assert 'rejected odometry 3' in log, 'NaN, undecodable bytes (no step) and the jump'


@pytest.mark.parametrize('failed_motor, off_pair, axis', [
    (2, (1, 3), ControllerState.AXIS_PITCH),
    (1, (0, 2), ControllerState.AXIS_ROLL),
])
def test_controller_follows_the_flight_mode(failed_motor, off_pair, axis):
    """DISARMED -> zeros; NOMINAL -> four rotors; the birotor: the failed pair exactly 0."""
    off = [i in off_pair for i in range(4)]
    only_failed = [i == failed_motor - 1 for i in range(4)]
    with controller(**EXACT) as process, ros_after(process) as ros:
        graph = Graph(ros, process)
        graph.step(0, FlightMode.MODE_DISARMED)
        graph.step(1, FlightMode.MODE_NOMINAL)
        graph.step(2, FlightMode.MODE_FAILURE_DETECTED, failed_motor=failed_motor,
                   motors_off=only_failed)
        for k in (3, 4, 5):
            graph.step(k, FlightMode.MODE_EMERGENCY_LANDING, failed_motor=failed_motor,
                       motors_off=off)
        code = process.stop()
    process.assert_exit(0, code)
    commands = [list(c.data) for c in graph.commands]
    states = graph.states
    assert commands[0] == [0.0] * 4 and states[0].law == ControllerState.LAW_NONE
    assert states[1].law == ControllerState.LAW_NOMINAL and min(commands[1]) > 0.0
    for k in (2, 3, 4, 5):
        assert states[k].law == ControllerState.LAW_BIROTOR_PAPER
        assert states[k].controlled_axis == axis
        assert [commands[k][i] for i in off_pair] == [0.0, 0.0], commands[k]
        running = [commands[k][i] for i in range(4) if i not in off_pair]
        assert min(running) > 0.0, commands[k]
    assert all(s.input_status == ControllerState.INPUT_OK for s in states)


def test_controller_bad_parameter_exits_2_naming_it():
    with controller(input_sync='sometimes') as process:
        code = process.wait_exit(20.0)
    process.assert_exit(2, code)
    assert "[FATAL] invalid configuration: parameter 'input_sync'" in process.stderr()


def test_step_inputs_wake_the_node_only_while_a_step_waits():
    """Exact sync: the setpoint and mode subscriptions are passive (birotor_node_kit.executor)
    except while an odometry step waits for them; then they wake the node."""
    with in_process_node(ControllerNode, input_sync='exact', use_sim_time=True) as node:
        def passive() -> list[bool]:
            return [getattr(s, PASSIVE_ATTRIBUTE, False) for s in node._step_inputs]

        zero = (0.0, 0.0, 0.0)
        assert passive() == [True, True]
        node._on_setpoint(setpoint_message(0, HOVER_POINT, zero, zero, zero, zero, 0.0, 0, 1))
        node._on_odometry(odometry_message(PERIOD_NS, HOVER_POINT, zero, (1.0, 0.0, 0.0, 0.0),
                                           zero))
        assert passive() == [False, False], 'a waiting step must be woken by its inputs'
        node._on_setpoint(setpoint_message(PERIOD_NS, HOVER_POINT, zero, zero, zero, zero,
                                           0.0, 0, 1))
        assert passive() == [False, False] and len(node.compute_times_s) == 0
        mode = FlightMode(mode=FlightMode.MODE_NOMINAL)
        mode.header.stamp = from_nanoseconds(PERIOD_NS)
        node._on_mode(mode)
        assert len(node.compute_times_s) == 1, 'the step ran once its inputs were there'
        assert passive() == [True, True]


def test_stale_odometry_is_held_when_the_sim_time_runs_on():
    """Real time: /clock runs on, odometry stops. The watchdog (polled on the wall clock,
    decided in sim time) holds with INPUT_ODOMETRY_STALE once odometry_timeout_periods have
    passed in sim time, and not before."""
    from rosgraph_msgs.msg import Clock

    process = controller(odometry_timeout_periods=5, **EXACT)
    with process, ros_after(process) as ros:
        graph = Graph(ros, process)
        clock = ros.node.create_publisher(Clock, topics.CLOCK, topics.QOS_CLOCK)
        ros.wait_for_subscribers(clock, processes=[process])
        clock.publish(Clock(clock=from_nanoseconds(0)))
        graph.step(0)
        clock.publish(Clock(clock=from_nanoseconds(4 * PERIOD_NS)))  # 4 periods: not yet
        ros.observe(NO_OUTPUT_WINDOW_S)
        assert len(graph.states) == 1, 'held before the timeout'
        clock.publish(Clock(clock=from_nanoseconds(5 * PERIOD_NS)))
        ros.wait_for(lambda: len(graph.states) >= 2, 10.0, 'a held step', [process])
        code = process.stop()
    process.assert_exit(0, code)
    held = graph.states[1]
    assert held.input_status == ControllerState.INPUT_ODOMETRY_STALE
    assert to_nanoseconds(held.header.stamp) == 5 * PERIOD_NS
    assert 'odometry stale: none since t = 0.000 s' in process.stderr()


def test_inputs_stamped_far_from_the_clock_are_refused_and_step_nothing():
    """A mode or setpoint 100 s ahead would prune every real one from the step tables; an
    odometry 100 s ahead or at sec = 2^31-1 (with NaN too) would run a step: all refused,
    counted, no command. Inputs the lookahead stamps ahead are taken."""
    with in_process_node(ControllerNode, use_sim_time=True) as node:
        node.get_clock().set_ros_time_override(Time(nanoseconds=1000 * PERIOD_NS))
        zero, unit = (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0)
        commands = []
        node._command_pub.publish = commands.append
        for k in (1000, 1002, 1000 + 10_000):  # now, two periods ahead, 100 s ahead
            mode = FlightMode(mode=FlightMode.MODE_NOMINAL)
            mode.header.stamp = from_nanoseconds(k * PERIOD_NS)
            node._on_mode(mode)
            node._on_setpoint(setpoint_message(k * PERIOD_NS, HOVER_POINT, zero, zero, zero,
                                               zero, 0.0, 0, 1))
        assert sorted(node._modes) == sorted(node._setpoints) == [1000 * PERIOD_NS,
                                                                  1002 * PERIOD_NS]
        for stamp_ns, z in ((110 * 10**9, 1.0), ((2**31 - 1) * 10**9, 1.0),
                            ((2**31 - 1) * 10**9, math.nan)):
            node._on_odometry(odometry_cdr(stamp_ns, (0.0, 0.0, z), zero, unit, zero))
        assert node._stamps.refused == 5 and commands == []
        node._on_odometry(odometry_cdr(1000 * PERIOD_NS, HOVER_POINT, zero, unit, zero))
        assert len(commands) == 1 and node._last_step_ns == 1000 * PERIOD_NS
