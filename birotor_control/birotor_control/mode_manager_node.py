"""ROS 2 node of the fault injector / mode manager; the state machine is mode_manager.py.

Once per control period, driven by the measured odometry of step k (time t_k), the node calls
`ModeManager.step(t_k + n T, odometry(t_k), touchdown)` (n = `lookahead_periods`, default 2)
and publishes the returned status as birotor_msgs/FlightMode stamped t_k + n T: the mode
that applies from step k + n. Fault detection is time-based, so a fault with onset t_o and
detection latency L still switches the mode exactly at the first step at or after t_o + L;
touchdown and odometry failsafes are decided on odometry n periods old. The controller and
planner thus have the mode of a step n periods before they need it, which keeps the
lock-step graph deterministic without putting the mode manager and the planner on its
critical path (simulator -> controller -> simulator). FlightMode is latched (transient
local) and published every period as a heartbeat.

The failure detector (failure_detector.py) runs here, inside the core, at the control rate:
the decision it drives, NOMINAL -> FAILURE_DETECTED with the failed motor, is this node's,
so no extra hop or process sits between the residual and the switch (a node of its own
would add a topic per step to the lock-step graph and a process to the CPU budget), and
the node already takes every odometry. It decides on the odometry of step k, so its switch
applies from t_k + n T like every mode: the lookahead adds n periods to the detector's own
latency (the oracle's time-based switch does not pay it). With the odometry of step k it
needs the rotor speeds commanded on step k-1, held from t_k-1 to t_k: it takes them stamped
from birotor_msgs/ControllerState, and in lock-step (`command_sync: exact`) an odometry
waits for its command as the controller waits for its setpoint and mode (no cycle: the
controller's step k-1 needed only the mode stamped t_k-1, published n periods earlier). Its
state goes out on `failure_detector/state` (birotor_msgs/FailureDetectorState) with every
odometry. `faults_annunciated: false`: scheduled faults are released to the simulator and
nobody announces them; only the detector's decision switches.

Faults the core releases are published on `fault/injected` ahead of their onset, so the
simulator holds them before the onset step. Run-time faults come through the `inject_fault`
service (birotor_msgs/InjectFault), the operator's kill switch through ``disarm``
(birotor_msgs/Disarm: DISARMED at once, ModeManager.request_disarm). In real time, a wall of
missing odometry is still stepped (a timer polls the sim time once per control period of wall
time), so the stale-odometry failsafe fires.
"""

from __future__ import annotations

from collections import deque
import time

from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from birotor_control.mode_heartbeat import Heartbeat, HeartbeatSchedule, invalid_odometry
from birotor_control.mode_manager import ModeManager, RotorCommandSample
from birotor_control.mode_manager_parameters import PARAMETERS, config_from_parameters
from birotor_msgs.msg import (
    ControllerState,
    FailureDetectorState,
    FlightMode,
    MotorFault,
    Touchdown,
)
from birotor_msgs.srv import Disarm, InjectFault
from birotor_msgs_py import topics
from birotor_msgs_py.conversions import (
    controller_command_sample,
    failure_detector_state_cdr,
    flight_mode_cdr,
    odometry_sample,
)
from birotor_msgs_py.samples import InvalidMessageError, OdometrySample
from birotor_node_kit.executor import take_queued
from birotor_node_kit.node_support import StampCheck, declare_parameters, spin_node, uses_sim_time
from birotor_node_kit.stamps import NS_PER_S, from_nanoseconds, from_seconds, to_nanoseconds


class _DetectorInputs:
    """The failure detector's inputs in the node: the command of each step, stamped.

    The detector needs, with the odometry of step k, the rotor speeds commanded on step k-1
    (held from t_k-1 to t_k): birotor_msgs/ControllerState rotor_speed_command, stamped
    t_k-1. In lock-step ('exact') the odometry of step k waits for it, as the controller
    waits for its setpoint and mode, so the run is deterministic; it is published before the
    simulator can advance to t_k, so the wait is short.
    """

    def _init_detector_io(self, values: dict) -> None:
        self._commands: dict[int, tuple[float, float, float, float]] = {}
        # odometries waiting for the command of their previous step, oldest first:
        # (stamp_ns, sample, wall time of arrival)
        self._pending: deque[tuple[int, OdometrySample, float]] = deque()
        self._last_odometry_ns: int | None = None
        self.command_sync_fallbacks = 0
        self._exact_commands = values['command_sync'] == 'exact'
        self._command_timeout_s = values['command_sync_timeout_s']
        # Both exist with the detector off too, so the graph has the same shape either way.
        self._detector_pub = self.create_publisher(
            FailureDetectorState, topics.FAILURE_DETECTOR_STATE, topics.QOS_STREAM)
        self.create_subscription(ControllerState, topics.CONTROLLER_STATE,
                                 self._on_controller_state, topics.QOS_STREAM, raw=True)
        if self._config.detector is not None and self._exact_commands:
            self.create_timer(0.01, self._on_command_watchdog,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _take_odometry(self, stamp_ns: int, odometry: OdometrySample) -> None:
        self._pending.append((stamp_ns, odometry, time.monotonic()))
        self._drain()

    def _drain(self, fallback: bool = False) -> None:
        """Step the waiting odometries, in order, while their commands are here.

        The command of step k-1 may arrive after the odometry of step k, even of step k+1
        (two topics, no order between them; the simulator runs up to the lookahead ahead).
        fallback: step the oldest without its command (the wait timed out).
        """
        wait = self._config.detector is not None and self._exact_commands
        while self._pending:
            stamp_ns, odometry, _since = self._pending[0]
            previous = self._last_odometry_ns
            if wait and previous is not None and previous not in self._commands:
                if not fallback:
                    return
                fallback = False
                self.command_sync_fallbacks += 1
                self.get_logger().warning(
                    f'no controller state stamped t = {previous * 1e-9:.3f} s for the '
                    f'odometry of t = {stamp_ns * 1e-9:.3f} s within '
                    f'{self._command_timeout_s:g} s: the detector steps without it '
                    f'({self.command_sync_fallbacks} so far)')
            self._pending.popleft()
            command = None
            if previous is not None and previous in self._commands:
                command = RotorCommandSample(previous * 1e-9, self._commands[previous])
            self._last_odometry_ns = stamp_ns
            self._handle_odometry(stamp_ns, odometry, command)

    def _on_controller_state(self, message: ControllerState | bytes) -> None:
        if self._config.detector is None:
            return
        try:
            stamp_ns, speeds = controller_command_sample(message)
        except InvalidMessageError as error:
            self.get_logger().warning(f'controller state ignored: {error}',
                                      throttle_duration_sec=1.0)
            return
        self._commands[stamp_ns] = speeds
        oldest = stamp_ns - 100 * self._period_ns
        for old in [s for s in self._commands if s < oldest]:
            del self._commands[old]
        self._drain()

    def _on_command_watchdog(self) -> None:
        if self._pending and time.monotonic() - self._pending[0][2] > self._command_timeout_s:
            self._drain(fallback=True)


class ModeManagerNode(_DetectorInputs, Node):
    """Thin wrapper of birotor_control.mode_manager.ModeManager."""

    def __init__(self, **node_options) -> None:
        """node_options go to rclpy's Node (context, parameter_overrides, ...)."""
        super().__init__('mode_manager', **node_options)
        values = declare_parameters(self, PARAMETERS)
        self._stamps = StampCheck(self, values)
        self._config = config_from_parameters(values)
        self._core = ModeManager(self._config)
        self._period_ns = round(self._config.control_period_s * 1e9)
        self._lookahead = values['lookahead_periods']
        self._heartbeats = HeartbeatSchedule(self._core, self._config.control_period_s,
                                             self._lookahead)
        self._mode_pub = self.create_publisher(FlightMode, topics.FLIGHT_MODE,
                                               topics.QOS_LATCHED_STREAM)
        self._fault_pub = self.create_publisher(MotorFault, topics.FAULT_INJECTED,
                                                topics.QOS_LATCHED_LIST)
        # Every control period: the odometry in, the heartbeat out, as CDR bytes (conversions).
        self.create_subscription(Odometry, topics.ODOMETRY, self._on_odometry,
                                 topics.QOS_STREAM, raw=True)
        self._touchdown_sub = self.create_subscription(
            Touchdown, topics.TOUCHDOWN, self._on_touchdown, topics.QOS_LATCHED)
        self.create_service(InjectFault, topics.INJECT_FAULT_SERVICE, self._on_inject)
        self.create_service(Disarm, topics.DISARM_SERVICE, self._on_disarm)
        self._init_detector_io(values)
        if uses_sim_time(self):
            # Polled on the wall clock, decided in sim time (see _on_timer): a sim-time timer
            # would wake the node at every /clock tick of a lock-step run for nothing.
            self.create_timer(self._config.control_period_s, self._on_timer,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))
        faults = ', '.join(f'motor {f.motor} eff {f.effectiveness:g} at {f.onset_time_s:g} s'
                           for f in self._config.scheduled_faults) or 'none'
        self.get_logger().info(
            f'mode manager ready: start {self._config.start_mode.name}, scheduled faults: '
            f'{faults}, detection latency {self._config.detection_latency_s * 1e3:g} ms')

    def _on_touchdown(self, message: Touchdown) -> None:
        # The schedule steps it once, with the first odometry at or after the contact (the
        # in-process engine reports it the same way; HeartbeatSchedule.report_touchdown).
        stamp_ns = to_nanoseconds(message.header.stamp)
        if not self._heartbeats.report_touchdown(stamp_ns):
            first_ns = self._heartbeats.first_stamp_ns
            since = ('before any odometry' if first_ns is None else
                     f'before the first odometry, t = {first_ns * 1e-9:.3f} s')
            self.get_logger().info(f'touchdown at t = {stamp_ns * 1e-9:.3f} s ignored: reported '
                                   f'{since} (not a landing of this flight)')

    def _on_odometry(self, message: Odometry | bytes) -> None:
        # The simulator publishes a step's touchdown before its odometry: take it first, so
        # that the order in which the executor runs the two callbacks does not matter (the
        # in-process engine reports it with the same odometry).
        take_queued(self._touchdown_sub)
        try:
            odometry = odometry_sample(message)
            stamp_ns = odometry.stamp_ns
        except InvalidMessageError as error:
            if error.stamp_ns is None:
                # no stamp to step on: the stale-odometry failsafe covers a stream of these
                self.get_logger().warning(f'odometry ignored: {error}',
                                          throttle_duration_sec=1.0)
                return
            self.get_logger().warning(f'invalid odometry: {error}', throttle_duration_sec=1.0)
            stamp_ns = error.stamp_ns
            odometry = invalid_odometry(stamp_ns)
        if self._stamps.refuses(stamp_ns, 'odometry'):
            return  # a stamp off the clock steps nothing (the stale failsafe covers a stream)
        self._take_odometry(stamp_ns, odometry)

    def _handle_odometry(self, stamp_ns: int, odometry: OdometrySample,
                         command: RotorCommandSample | None) -> None:
        """Step the core on one odometry (the heartbeats it owes, then its own)."""
        heartbeats, skipped = self._heartbeats.on_odometry(stamp_ns, odometry, command)
        if skipped:
            # Every period gets its heartbeat: stamps this odometry skipped over (the odometry
            # they were owed on never came) were stepped without odometry, and said. Without
            # them the controller would wait for a heartbeat that never comes.
            missing_s = (heartbeats[0].stamp_ns - self._heartbeats.lookahead_ns) * 1e-9
            self.get_logger().warning(
                f'odometry for t = {missing_s:.3f} s never came before t = '
                f'{stamp_ns * 1e-9:.3f} s: {skipped} heartbeat(s) stepped without it '
                f'({self.skipped_heartbeats} so far)')
        for heartbeat in heartbeats:
            self._publish(heartbeat)
        if heartbeats and heartbeats[-1].status.detector is not None:
            self._detector_pub.publish(failure_detector_state_cdr(
                round(odometry.time_s * NS_PER_S), heartbeats[-1].status.detector,
                not self._config.faults_annunciated))

    @property
    def skipped_heartbeats(self) -> int:
        """Heartbeats stepped without their odometry so far."""
        return self._heartbeats.skipped_heartbeats

    def _on_timer(self) -> None:
        """In real time, keep stepping when odometry stops (stale-odometry failsafe).

        Only once the sim time is two periods past the last heartbeat. In lock-step this node
        may lag: the simulator can publish the state one period past the last heartbeat
        while this node has not taken the odometry that heartbeat's successor is owed on
        (rclpy's /clock subscription keeps only the newest tick, so the time runs ahead of
        the queued odometry). Stepping then, at one period, published a heartbeat ahead of
        that odometry, whose own heartbeat was then dropped as out of date: the controller
        waited 3 s for it and fell back (seen once on a loaded CI run). Every owed stamp is
        stepped, without odometry.
        """
        last_ns = self._heartbeats.last_stamp_ns
        if last_ns is None or self._pending:
            return  # an odometry waiting for its command is stepped when the command comes
        now_ns = self.get_clock().now().nanoseconds
        if now_ns - last_ns >= 2 * self._period_ns:
            due_ns = (now_ns // self._period_ns + 1) * self._period_ns
            for heartbeat in self._heartbeats.step_without_odometry(due_ns + self._period_ns,
                                                                    now_ns):
                self._publish(heartbeat)

    def _publish(self, heartbeat: Heartbeat) -> None:
        stamp_ns, status = heartbeat.stamp_ns, heartbeat.status
        for fault in status.faults_to_inject:
            message = MotorFault(motor=fault.motor, effectiveness=float(fault.effectiveness),
                                 onset=from_seconds(fault.onset_time_s))
            message.header.stamp = from_nanoseconds(stamp_ns)
            self._fault_pub.publish(message)
            self.get_logger().info(
                f'fault released to the simulator: motor {fault.motor}, effectiveness '
                f'{fault.effectiveness:g}, onset {fault.onset_time_s:.3f} s')
        for transition in status.new_transitions:
            self.get_logger().info(
                f't = {transition.time_s:.3f} s: '
                f"{transition.from_mode.name if transition.from_mode is not None else '-'} -> "
                f'{transition.to_mode.name} ({transition.reason.name}): {transition.detail}')
        self._mode_pub.publish(flight_mode_cdr(
            stamp_ns, status.mode, status.failed_motor, status.motors_off, status.reason,
            status.detail, heartbeat.transition_ns))

    def _on_inject(self, request: InjectFault.Request,
                   response: InjectFault.Response) -> InjectFault.Response:
        # "Now" in the graph's time: the step the last heartbeat was stamped for (the wall
        # clock would be wrong without use_sim_time).
        now_s = (self._heartbeats.last_stamp_ns or 0) * 1e-9
        accepted, text = self._core.inject(int(request.motor), float(request.effectiveness),
                                           now_s, float(request.delay))
        response.accepted = bool(accepted)
        response.message = text
        line = (f'inject_fault(motor {request.motor}, effectiveness {request.effectiveness:g}, '
                f'delay {request.delay:g} s): {text}')
        # One call site per severity: rclpy refuses a call site whose severity changes.
        if accepted:
            self.get_logger().info(line)
        else:
            self.get_logger().warning(line)
        return response

    def _on_disarm(self, _request: Disarm.Request, response: Disarm.Response) -> Disarm.Response:
        # Effective from the step of the last heartbeat: the next heartbeat says DISARMED.
        now_s = (self._heartbeats.last_stamp_ns or 0) * 1e-9
        accepted, text = self._core.request_disarm(now_s)
        response.accepted = bool(accepted)
        response.message = text
        line = f'disarm requested: {text}'
        if accepted:
            self.get_logger().warning(line)
        else:
            self.get_logger().info(line)
        return response


def main(args: list[str] | None = None) -> int:
    """``ros2 run birotor_control mode_manager``: spin the node until Ctrl-C; the exit code."""
    return spin_node(ModeManagerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
