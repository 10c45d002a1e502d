"""ROS 2 node of the vehicle simulator: converts messages, declares parameters, calls the core.

Publishes /clock, the measured and ground-truth odometry, the applied rotor speeds, touchdown
events and what Foxglove's 3D panel draws; subscribes to rotor-speed commands and injected
motor faults. Two time modes:

* real time (``lockstep: false``, for runs by hand): a wall-clock timer advances the physics
  one control period at a time, at ``real_time_factor`` times real time, with the last valid
  command (an ESC holds its last setpoint). With ``hold_until_commanded`` (default) the time
  runs but the vehicle is held in its initial state until a command drives a rotor: a
  vehicle started in the air waits for the flight software instead of falling;
* lock-step (``lockstep: true``, for scenarios): the simulator advances one control period
  only when the command stamped with the current step's time has arrived, so a run is as fast
  as the graph allows and gives the same numbers every time for the same seed. A command that
  does not come within ``lockstep_timeout_s`` of wall time ends the node with exit code 3
  (fails loudly instead of hanging). ``lockstep_real_time_factor`` > 0 paces it: a step is
  never taken before its sim time divided by that factor of wall time since the start (to
  watch a lock-step run live), still with the same numbers.

Besides the mode manager's announced faults (``fault/injected``), the simulator takes the
PX4-Gazebo-style trigger ``motor_failure/motor_number`` (std_msgs/Int32): motor 1..4 loses its
propeller at once (effectiveness 0 from the current step), 0 restores the motor it failed.
The flight software is not told: only a detector can notice. What the trigger applied is
published on ``fault/triggered`` (MotorFault: the motor, effectiveness 0 lost or 1 restored,
the sim time it applies from), the ground truth the recorded run is scored against.

Both modes wait, before the first step, until ``wait_for_subscribers`` subscriptions are
matched on ``odometry`` (the launcher sets it to the number of nodes that listen), so that no
node misses the first state. Started with ``paused: true``, the simulator also holds the first
step until ``paused`` is set to false at run time (``ros2 param set /simulator paused false``,
or the SetParameters service): the launcher starts it with the other nodes, paused, so that
its start-up overlaps theirs, and releases it once the whole graph has discovered itself.
Pausing a simulation that has started is refused.
"""

from __future__ import annotations

from collections.abc import Sequence
import math
import time
from typing import TYPE_CHECKING

from geometry_msgs.msg import Point, PoseStamped, TransformStamped
from nav_msgs.msg import Odometry, Path
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMessage
from std_msgs.msg import ColorRGBA, Float64MultiArray, Int32
from visualization_msgs.msg import Marker, MarkerArray

from birotor_msgs.msg import MotorFault as MotorFaultMessage
from birotor_msgs.msg import Touchdown as TouchdownMessage
from birotor_msgs_py import topics
from birotor_msgs_py.conversions import clock_cdr, odometry_cdr, rotor_speed_cdr, rotor_speeds
from birotor_msgs_py.samples import InvalidMessageError
from birotor_node_kit.node_support import (
    FatalNodeError,
    declare_parameters,
    log_at_exit,
    spin_node,
    timing_samples,
)
from birotor_node_kit.stamps import from_nanoseconds, to_nanoseconds
from birotor_sim.sim_parameters import PARAMETERS, simulation_from_parameters
from birotor_sim.simulator import Simulator, State, Touchdown
from birotor_sim.stepping import ControlPeriodStepper, StepOutput

if TYPE_CHECKING:
    from builtin_interfaces.msg import Time

_MOTOR_COLOURS = {
    'running': ColorRGBA(r=0.1, g=0.8, b=0.2, a=0.9),
    'off': ColorRGBA(r=0.5, g=0.5, b=0.5, a=0.6),
    'failed': ColorRGBA(r=0.9, g=0.1, b=0.1, a=0.9),
}


class SimulatorNode(Node):
    """The simulator node; all physics is in birotor_sim.simulator.Simulator."""

    def __init__(self, **node_options) -> None:
        """node_options go to rclpy's Node (context, parameter_overrides, ...)."""
        super().__init__('simulator', **node_options)
        values = declare_parameters(self, PARAMETERS)
        setup = simulation_from_parameters(values)
        self._vehicle = setup.vehicle
        self._period_s = setup.period_s
        self._period_ns = setup.period_ns
        config, initial, noise = setup.config, setup.initial, setup.config.noise
        self._stepper = ControlPeriodStepper(Simulator(self._vehicle, config, initial),
                                             self._period_s, values['end_time_s'],
                                             values['command_delay_periods'])
        self._sim = self._stepper.simulator
        self._noise = noise
        self._lockstep = values['lockstep']
        self._lockstep_timeout_s = values['lockstep_timeout_s']
        self._pace = values['lockstep_real_time_factor'] if self._lockstep else 0.0
        self._pace_origin = 0.0  # monotonic time of the first step (paced lock-step)
        self._step_due = False  # paced lock-step: the command came, the wall time not yet
        self._triggered_motor = 0  # the motor motor_failure/motor_number failed (0: none)
        self._wait_for_subscribers = values['wait_for_subscribers']
        self._settle_s = values['startup_settle_s']
        self._paused = values['paused']
        self._holding = values['hold_until_commanded'] and not self._lockstep
        self._matched_at: float | None = None
        self._visualization_every = max(1, round(
            1.0 / (values['visualization_rate_hz'] * self._period_s)))
        self._trail_length = values['trail_length']
        self._trail_every = max(1, round(1.0 / (values['trail_rate_hz'] * self._period_s)))
        self._time_ns = 0
        self._step = 0
        self._started = False
        self._finished = False
        self._waiting_since = time.monotonic()
        self.rejected_commands = 0
        self.clamped_commands = 0  # commands above max_rotor_speed_rad_s (clamped to it)
        self.applied_commands = 0
        # Lock-step timing (logged at exit): wall time from publishing a step's state to the
        # command for it (the rest of the graph), and the simulator's own time per step.
        self.command_waits_s = timing_samples()
        self.step_times_s = timing_samples()
        self._faulted_motors: set[int] = set()

        self._clock_pub = self.create_publisher(ClockMessage, topics.CLOCK, topics.QOS_CLOCK)
        self._odom_pub = self.create_publisher(
            Odometry, topics.ODOMETRY, topics.QOS_STREAM)
        self._truth_pub = self.create_publisher(
            Odometry, topics.ODOMETRY_GROUND_TRUTH, topics.QOS_STREAM)
        self._applied_pub = self.create_publisher(
            Float64MultiArray, topics.ROTOR_SPEEDS_APPLIED, topics.QOS_STREAM)
        self._touchdown_pub = self.create_publisher(
            TouchdownMessage, topics.TOUCHDOWN, topics.QOS_LATCHED)
        self._transform_pub = self.create_publisher(
            TransformStamped, topics.VEHICLE_TRANSFORM, topics.QOS_STREAM)
        self._markers_pub = self.create_publisher(
            MarkerArray, topics.VEHICLE_MARKERS, topics.QOS_STREAM)
        self._trail_pub = self.create_publisher(Path, topics.VEHICLE_TRAIL, topics.QOS_LATCHED)
        self._triggered_pub = self.create_publisher(
            MotorFaultMessage, topics.FAULT_TRIGGERED, topics.QOS_LATCHED_LIST)
        self._trail = Path()
        self._trail.header.frame_id = topics.WORLD_FRAME
        self._markers: MarkerArray | None = None  # built at the first publication

        # Hot path, once per control step: raw CDR, converted by birotor_msgs_py.conversions.
        self.create_subscription(Float64MultiArray, topics.ROTOR_SPEEDS_COMMAND,
                                 self._on_command, topics.QOS_STREAM, raw=True)
        self.create_subscription(MotorFaultMessage, topics.FAULT_INJECTED, self._on_fault,
                                 topics.QOS_LATCHED_LIST)
        self.create_subscription(Int32, topics.MOTOR_FAILURE, self._on_motor_failure,
                                 topics.QOS_COMMAND)

        steady = Clock(clock_type=ClockType.STEADY_TIME)
        if self._lockstep:
            self._watchdog = self.create_timer(0.05, self._on_watchdog, clock=steady)
            if self._pace:
                self._pacer = self.create_timer(min(0.005, self._period_s / self._pace),
                                                self._on_pacer, clock=steady)
        else:
            self._tick = self.create_timer(self._period_s / values['real_time_factor'],
                                           self._on_real_time_tick, clock=steady)
        self._startup = self.create_timer(0.02, self._try_start, clock=steady)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.get_logger().info(
            f"simulator ready: {'lock-step' if self._lockstep else 'real-time'}, physics "
            f"{values['physics_dt_s'] * 1e3:g} ms, control period {self._period_s * 1e3:g} ms, "
            f"gyroscopic model '{config.gyroscopic_model.value}', waiting for "
            f'{self._wait_for_subscribers} odometry subscriber(s)'
            + (" and for 'paused' to be set to false" if self._paused else ''))

    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        """Run-time changes: 'paused' may go from true to false before the first step."""
        paused = next((bool(p.value) for p in parameters if p.name == 'paused'), None)
        if paused is None:
            return SetParametersResult(successful=True)
        if paused and self._started:
            return SetParametersResult(
                successful=False, reason='the simulation is running: pausing it is not '
                'supported (start it paused with -p paused:=true)')
        if self._paused and not paused:
            self.get_logger().info("'paused' set to false: the simulation starts once its "
                                   'subscribers have matched')
        self._paused = paused
        return SetParametersResult(successful=True)

    # ---- start and stepping -------------------------------------------------------------
    def _try_start(self) -> None:
        if self._started:
            return
        if self._odom_pub.get_subscription_count() < self._wait_for_subscribers:
            self._matched_at = None
            return
        if self._matched_at is None:
            self._matched_at = time.monotonic()
        if time.monotonic() - self._matched_at < self._settle_s or self._paused:
            return
        self._started = True
        self._startup.cancel()
        self._waiting_since = time.monotonic()
        self._pace_origin = self._waiting_since
        self.get_logger().info('simulation started' + (
            ': holding the initial state until a rotor command drives a rotor'
            if self._holding else ''))
        self._publish_state(self._stepper.start())

    def _advance_one_period(self) -> None:
        output = self._stepper.hold() if self._holding else self._stepper.advance()
        self._step = output.step
        self._time_ns = output.time_ns
        for touchdown in output.touchdowns:
            self._publish_touchdown(touchdown)
        if output.finished:
            self._finished = True
            self.get_logger().info(f'end time {self._time_ns * 1e-9:g} s reached; holding')
        self._publish_state(output)
        self._waiting_since = time.monotonic()

    def _on_real_time_tick(self) -> None:
        if self._started and not self._finished:
            self._advance_one_period()

    def _on_watchdog(self) -> None:
        if not self._started or self._finished or self._step_due:
            return
        waited = time.monotonic() - self._waiting_since
        if waited > self._lockstep_timeout_s:
            raise FatalNodeError(
                f'lock-step: no rotor command for step t = {self._time_ns * 1e-9:.3f} s within '
                f'{self._lockstep_timeout_s:g} s of wall time (is the controller running?)')

    # ---- inputs ---------------------------------------------------------------------------
    def _on_command(self, message: Float64MultiArray | bytes) -> None:
        try:
            speeds = rotor_speeds(message)
            self._stepper.set_command(speeds)
        except (InvalidMessageError, ValueError) as error:
            self.rejected_commands += 1
            self.get_logger().error(
                f'rotor command rejected ({self.rejected_commands} so far), keeping the last '
                f'valid one: {error}', throttle_duration_sec=1.0)
            return
        self.applied_commands += 1
        limit = self._vehicle.max_rotor_speed_rad_s
        if np.any(speeds > limit + 1e-6):
            self.clamped_commands += 1
            self.get_logger().warning(
                f'rotor command {speeds.tolist()} rad/s above the limit {limit:g} rad/s: '
                f'clamped to it ({self.clamped_commands} so far)', throttle_duration_sec=1.0)
        if self._holding and np.any(speeds > 0.0):
            self._holding = False
            self.get_logger().info('first rotor command that drives a rotor: the simulation '
                                   'runs')
        if self._lockstep and self._started and not self._finished:
            self._step_due = True
            self._on_pacer()

    def _on_pacer(self) -> None:
        """Take the lock-step step whose command came, unless pacing holds it back."""
        if not self._step_due:
            return
        started = time.monotonic()
        if self._pace and started < self._pace_origin + (
                self._time_ns + self._period_ns) * 1e-9 / self._pace:
            return  # the pacer timer takes it when its wall time has come
        self._step_due = False
        self.command_waits_s.append(started - self._waiting_since)
        self._advance_one_period()
        self.step_times_s.append(time.monotonic() - started)

    def _on_fault(self, message: MotorFaultMessage) -> None:
        onset_s = to_nanoseconds(message.onset) * 1e-9
        try:
            fault = self._stepper.add_fault(message.motor, message.effectiveness, onset_s)
        except ValueError as error:
            self.get_logger().error(f'motor fault rejected: {error}')
            return
        if onset_s < self._sim.time_s - 1e-9:
            self.get_logger().warning(
                f'motor fault for t = {onset_s:.3f} s arrived at t = {self._sim.time_s:.3f} s; '
                'applied from now')
        if fault.effectiveness < 1.0:
            self._faulted_motors.add(fault.motor)
        self.get_logger().info(
            f'motor {fault.motor} fault: effectiveness {fault.effectiveness:g} from '
            f't = {fault.onset_time_s:.3f} s')

    def _on_motor_failure(self, message: Int32) -> None:
        """The unannounced trigger: motor 1..4 fails now (effectiveness 0), 0 restores the
        motor it failed. One triggered motor at a time (PX4's MotorFailureSystem)."""
        number = int(message.data)
        if not 0 <= number <= 4:
            self.get_logger().error(f'motor_failure/motor_number {number} ignored: valid are '
                                    '1..4 (the motor to fail) and 0 (restore)')
            return
        now_s = self._sim.time_s
        previous = self._triggered_motor
        if previous and previous != number:
            self._stepper.add_fault(previous, 1.0, now_s)
            self._faulted_motors.discard(previous)
            self._publish_triggered(previous, 1.0, now_s)
            self.get_logger().info(f'motor {previous} restored at t = {now_s:.3f} s '
                                   '(motor_failure/motor_number)')
        self._triggered_motor = number
        if number and number != previous:
            self._stepper.add_fault(number, 0.0, now_s)
            self._faulted_motors.add(number)
            self._publish_triggered(number, 0.0, now_s)
            self.get_logger().warning(f'motor {number} propeller lost at t = {now_s:.3f} s '
                                      '(motor_failure/motor_number, unannounced)')

    def _publish_triggered(self, motor: int, effectiveness: float, onset_s: float) -> None:
        """fault/triggered: what a trigger applied, from sim time ``onset_s`` [s]."""
        message = MotorFaultMessage(motor=motor, effectiveness=effectiveness,
                                    onset=from_nanoseconds(round(onset_s * 1e9)))
        message.header.stamp = message.onset
        self._triggered_pub.publish(message)

    # ---- outputs --------------------------------------------------------------------------
    def _publish_state(self, output: StepOutput) -> None:
        """Measured odometry first (it starts the controller's step), then the rest.

        The per-step messages are published as CDR bytes (conversions.*_cdr): the same
        messages, without rclpy's conversion of message objects.
        """
        stamp = from_nanoseconds(self._time_ns)
        truth, measured = output.truth, output.measured
        noise = self._noise
        self._odom_pub.publish(odometry_cdr(
            self._time_ns, measured.position_m, measured.velocity_mps,
            measured.orientation_wxyz, measured.angular_velocity_rad_s,
            pose_variances=[noise.position_variance_m2] * 3
            + [noise.orientation_variance_rad2] * 3,
            twist_variances=[noise.velocity_variance_m2_s2] * 3
            + [noise.angular_velocity_variance_rad2_s2] * 3))
        self._clock_pub.publish(clock_cdr(self._time_ns))
        # Messages nobody listens to are not built (it is the hot path of a lock-step run).
        if self._truth_pub.get_subscription_count():
            self._truth_pub.publish(odometry_cdr(
                self._time_ns, truth.position_m, truth.velocity_mps, truth.orientation_wxyz,
                truth.angular_velocity_rad_s))
        if self._applied_pub.get_subscription_count():
            self._applied_pub.publish(rotor_speed_cdr(truth.rotor_speeds_rad_s))
        if self._step % self._visualization_every == 0:
            self._publish_visualization(truth, stamp)

    def _publish_touchdown(self, touchdown: Touchdown) -> None:
        message = TouchdownMessage()
        message.header.stamp = from_nanoseconds(round(touchdown.time_s * 1e9))
        message.header.frame_id = topics.WORLD_FRAME
        message.position.x, message.position.y, message.position.z = (
            float(v) for v in touchdown.position_m)
        message.vertical_speed = float(touchdown.vertical_speed_mps)
        message.horizontal_speed = float(touchdown.horizontal_speed_mps)
        message.tilt = float(touchdown.tilt_rad)
        message.spin_rate = float(touchdown.spin_rate_rad_s)
        self._touchdown_pub.publish(message)
        self.get_logger().info(
            f'touchdown at t = {touchdown.time_s:.3f} s: vertical speed '
            f'{touchdown.vertical_speed_mps:.3f} m/s, tilt {math.degrees(touchdown.tilt_rad):.1f}'
            f' deg, spin {touchdown.spin_rate_rad_s:.2f} rad/s')

    def _publish_visualization(self, truth: State, stamp: Time) -> None:
        transform = TransformStamped()
        transform.header.stamp = stamp
        transform.header.frame_id = topics.WORLD_FRAME
        transform.child_frame_id = topics.BODY_FRAME
        t = transform.transform
        t.translation.x, t.translation.y, t.translation.z = (float(v) for v in truth.position_m)
        w, x, y, z = (float(v) for v in truth.orientation_wxyz)
        t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z = w, x, y, z
        self._transform_pub.publish(transform)
        self._markers_pub.publish(self._vehicle_markers(truth, stamp))
        pose = PoseStamped()
        pose.header.stamp = stamp
        pose.header.frame_id = topics.WORLD_FRAME
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = (
            float(v) for v in truth.position_m)
        pose.pose.orientation.w, pose.pose.orientation.x = w, x
        pose.pose.orientation.y, pose.pose.orientation.z = y, z
        self._trail.header.stamp = stamp
        self._trail.poses.append(pose)
        del self._trail.poses[:-self._trail_length]
        if self._step % self._trail_every == 0:
            self._trail_pub.publish(self._trail)

    def destroy_node(self) -> None:
        """Log the step statistics once, then destroy the node."""
        if self.step_times_s:
            log_at_exit(self, _timing_summary(self.command_waits_s, self.step_times_s))
        if self.rejected_commands or self.clamped_commands:
            log_at_exit(self, f'rotor commands: {self.applied_commands} applied, of which '
                        f'{self.clamped_commands} clamped to the limit; '
                        f'{self.rejected_commands} rejected')
        super().destroy_node()

    def _vehicle_markers(self, truth: State, stamp: Time) -> MarkerArray:
        """Arms and rotors in base_link; rotors green running, grey off, red failed.

        The geometry is built once; each publication restamps it and sets the rotor colours
        (building twelve Markers every time cost more than the physics).
        """
        if self._markers is None:
            self._markers = self._vehicle_geometry()
        effectiveness = self._sim.effectiveness()
        for marker in self._markers.markers:
            marker.header.stamp = stamp
        for index, rotor in enumerate(self._markers.markers[1::3]):
            if effectiveness[index] < 1.0 and (index + 1) in self._faulted_motors:
                state = 'failed'
            elif truth.rotor_speeds_rad_s[index] > 1.0:
                state = 'running'
            else:
                state = 'off'
            rotor.color = _MOTOR_COLOURS[state]
        return self._markers

    def _vehicle_geometry(self) -> MarkerArray:
        """Arm, rotor and label of each motor (in that order), in base_link."""
        markers = MarkerArray()
        positions = self._vehicle.motor_positions_flu_m()
        for index in range(4):
            arm = Marker()
            arm.header.frame_id = topics.BODY_FRAME
            arm.ns, arm.id, arm.type = 'arms', index, Marker.LINE_LIST
            arm.scale.x = 0.015
            arm.color = ColorRGBA(r=0.2, g=0.2, b=0.25, a=1.0)
            arm.points = [_point(0.0, 0.0, 0.0), _point(*positions[index])]
            rotor = Marker()
            rotor.header.frame_id = topics.BODY_FRAME
            rotor.ns, rotor.id, rotor.type = 'rotors', index, Marker.CYLINDER
            rotor.pose.position = _point(*positions[index])
            rotor.pose.orientation.w = 1.0
            rotor.scale.x = rotor.scale.y = 0.2
            rotor.scale.z = 0.01
            label = Marker()
            label.header.frame_id = topics.BODY_FRAME
            label.ns, label.id, label.type = 'labels', index, Marker.TEXT_VIEW_FACING
            label.pose.position = _point(*(np.asarray(positions[index]) * 1.35))
            label.pose.orientation.w = 1.0
            label.scale.z = 0.06
            label.color = ColorRGBA(r=1.0, g=1.0, b=1.0, a=1.0)
            label.text = f'{index + 1}'
            markers.markers.extend([arm, rotor, label])
        return markers


def _timing_summary(command_waits_s: Sequence[float], step_times_s: Sequence[float]) -> str:
    waits, steps = np.asarray(command_waits_s), np.asarray(step_times_s)
    return (f'lock-step, last {steps.size} steps: per step, simulator '
            f'{steps.mean() * 1e6:.0f} us, waiting for the command {waits.mean() * 1e6:.0f} us '
            f'(p99 {np.percentile(waits, 99) * 1e6:.0f} us)')


def _point(x: float, y: float, z: float) -> Point:
    return Point(x=float(x), y=float(y), z=float(z))


def main(args: list[str] | None = None) -> int:
    """``ros2 run birotor_sim simulator``: spin the node until Ctrl-C; the exit code."""
    return spin_node(SimulatorNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
