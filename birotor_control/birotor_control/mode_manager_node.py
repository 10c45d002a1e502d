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
service (birotor_msgs/InjectFault). In real time, a wall of missing odometry is still stepped
(a timer polls the sim time once per control period of wall time), so the stale-odometry
failsafe fires.
"""

from __future__ import annotations

from collections import deque
from dataclasses import asdict
import math
import time

from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from birotor_control.failure_detector import FailureDetectorConfig, config_from_mapping
from birotor_control.mode_manager import (
    FlightModeId,
    ModeManager,
    ModeManagerConfig,
    OdometrySample,
    RotorCommandSample,
    scheduled_faults_from_lists,
)
from birotor_control.params import ModelParams
from birotor_msgs.msg import (
    ControllerState,
    FailureDetectorState,
    FlightMode,
    MotorFault,
    Touchdown,
)
from birotor_msgs.srv import InjectFault
from birotor_msgs_py import topics
from birotor_msgs_py.conversions import (
    InvalidMessageError,
    controller_command_sample,
    failure_detector_state_cdr,
    flight_mode_cdr,
    odometry_sample,
)
from birotor_msgs_py.node_support import (
    ParameterError,
    ParameterSpec,
    declare_parameters,
    section,
    spin_node,
    uses_sim_time,
)
from birotor_msgs_py.stamps import NS_PER_S, from_nanoseconds, from_seconds
from birotor_msgs_py.vehicle import vehicle_parameter_table

_DEFAULTS = ModeManagerConfig()
_DETECTOR = FailureDetectorConfig()

# The failure detector (failure_detector.py) and the switch it drives; the vehicle.*
# parameters (the vehicle file) are its model (3).
DETECTOR_PARAMETERS = (
    ParameterSpec('faults_annunciated', _DEFAULTS.faults_annunciated,
                  'true: scheduled faults are announced after detection_latency_s (the '
                  "paper's assumption, PX4 SYS_FAIL_MOT_OFF 'off'); false: nobody tells the "
                  'flight software, the detector must find them'),
    ParameterSpec('detector.enabled', True,
                  'run the failure detector (required with faults_annunciated false)'),
    ParameterSpec('detector_min_height_m', _DEFAULTS.detector_min_height_m,
                  'no detection below this height above ground (contact forces)', 'm', 0.0,
                  100.0),
    ParameterSpec('command_sync', 'latest',
                  "'exact' (lock-step): wait for the controller state of the previous step "
                  "before stepping on an odometry; 'latest': use what has come",
                  choices=('exact', 'latest')),
    ParameterSpec('command_sync_timeout_s', 1.0,
                  "'exact': wall time to wait for it, then step without it", 's', 1e-3, 60.0),
    ParameterSpec('detector.rate_noise_sigma_rad_s', _DETECTOR.rate_noise_sigma_rad_s,
                  'gyro white noise, 1 sigma per axis (0: noise-free)', 'rad/s', 0.0, 10.0),
    ParameterSpec('detector.velocity_noise_sigma_mps', _DETECTOR.velocity_noise_sigma_mps,
                  'velocity white noise, 1 sigma per axis (0: noise-free)', 'm/s', 0.0, 10.0),
    ParameterSpec('detector.disturbance_rad_s2', _DETECTOR.disturbance_rad_s2,
                  'unmodelled angular acceleration (gusts), 1 sigma', 'rad/s^2', 0.0, 1e3),
    ParameterSpec('detector.disturbance_vertical_mps2', _DETECTOR.disturbance_vertical_mps2,
                  'unmodelled vertical acceleration, 1 sigma', 'm/s^2', 0.0, 100.0),
    ParameterSpec('detector.inertia_uncertainty', _DETECTOR.inertia_uncertainty,
                  'relative bound on the inertia error (0: exact model)', '', 0.0, 1.0),
    ParameterSpec('detector.thrust_uncertainty', _DETECTOR.thrust_uncertainty,
                  'relative bound on the thrust coefficient / mass error (0: exact)', '', 0.0,
                  1.0),
    ParameterSpec('detector.threshold_sigma', _DETECTOR.threshold_sigma,
                  'flag a motor at loss - mismatch band >= this many sigma', '', 0.1, 100.0),
    ParameterSpec('detector.dwell_s', _DETECTOR.dwell_s,
                  'a flag must hold this long before a decision (0: at once)', 's', 0.0, 10.0),
    ParameterSpec('detector.failure_loss', _DETECTOR.failure_loss,
                  'loss (1 - effectiveness) at or above which a failure is decided', '', 0.01,
                  1.0),
    ParameterSpec('detector.min_loss', _DETECTOR.min_loss,
                  'smallest loss flagged (0: no lower bound)', '', 0.0, 1.0),
    ParameterSpec('detector.isolation_min_share', _DETECTOR.isolation_min_share,
                  "share of the whitened residual the motor's signature must explain", '',
                  0.0, 0.99),
    ParameterSpec('detector.slow_window_s', _DETECTOR.slow_window_s,
                  'partial-loss window (0: off; else >= two control periods)', 's', 0.0, 10.0),
    ParameterSpec('detector.max_gap_s', _DETECTOR.max_gap_s,
                  'samples further apart reset the filters and dwell (0: no check)', 's', 0.0,
                  10.0),
    ParameterSpec('detector.motor_time_constant_s', _DETECTOR.motor_time_constant_s,
                  'first-order rotor lag of the model (0: none)', 's', 0.0, 1.0),
    ParameterSpec('detector.gyroscopic_model', _DETECTOR.gyroscopic_model,
                  'rotor momentum of the model (docs/conventions.md)',
                  choices=('consistent', 'paper', 'none')),
) + vehicle_parameter_table({**asdict(ModelParams()), 'friction_coefficients': [0.0] * 3})

PARAMETERS = (
    ParameterSpec('control_period_s', _DEFAULTS.control_period_s, 'control period', 's',
                  1e-3, 0.1),
    ParameterSpec('detection_latency_s', _DEFAULTS.detection_latency_s,
                  'time from a fault onset to its detection (the modelled detector)', 's',
                  0.0, 10.0),
    ParameterSpec('failure_effectiveness_threshold',
                  _DEFAULTS.failure_effectiveness_threshold,
                  'effectiveness below which a fault is a failure (birotor); above it is a '
                  'partial loss the nominal law tolerates', '', 1e-6, 1.0),
    ParameterSpec('faults.motors', [0], 'scheduled faults: motor of each (1..4; [0] = none)',
                  '', 0, 4),
    ParameterSpec('faults.effectiveness', [0.0], 'scheduled faults: effectiveness of each',
                  '', 0.0, 1.0),
    ParameterSpec('faults.onset_time_s', [0.0], 'scheduled faults: onset time of each', 's',
                  0.0, 1e6),
    ParameterSpec('start_mode', 'nominal',
                  "'nominal', or 'emergency_landing' for the paper's case studies",
                  choices=('nominal', 'emergency_landing')),
    ParameterSpec('initial_failed_motor', 0,
                  'failed motor when starting in emergency_landing (1..4)', '', 0, 4),
    ParameterSpec('touchdown_height_m', _DEFAULTS.touchdown_height_m,
                  'touchdown from the state: height above ground below this', 'm', 1e-4, 10.0),
    ParameterSpec('touchdown_speed_mps', _DEFAULTS.touchdown_speed_mps,
                  'touchdown from the state: speed below this', 'm/s', 1e-4, 10.0),
    ParameterSpec('touchdown_dwell_s', _DEFAULTS.touchdown_dwell_s,
                  'touchdown from the state: for this long', 's', 0.0, 10.0),
    ParameterSpec('ground_height_m', _DEFAULTS.ground_height_m, 'ground height in odom', 'm',
                  -1e4, 1e4),
    ParameterSpec('disarm_delay_s', _DEFAULTS.disarm_delay_s, 'LANDED -> DISARMED after',
                  's', 0.0, 60.0),
    ParameterSpec('odometry_timeout_periods', _DEFAULTS.odometry_timeout_periods,
                  'odometry is stale after this many periods without a sample', '', 1, 1000),
    ParameterSpec('max_position_jump_m', _DEFAULTS.max_position_jump_m,
                  'implausible position jump per period', 'm', 1e-3, 100.0),
    ParameterSpec('max_velocity_jump_mps', _DEFAULTS.max_velocity_jump_mps,
                  'implausible velocity jump per period', 'm/s', 1e-3, 100.0),
    ParameterSpec('lookahead_periods', 2,
                  'the mode decided on the odometry of step k applies from step k + this; the '
                  'planner must use the same value', '', 1, 10),
    ParameterSpec('failsafe_disarm_s', _DEFAULTS.failsafe_disarm_s,
                  'in flight without valid odometry this long -> DISARMED (0 = never)', 's',
                  0.0, 1e6),
) + DETECTOR_PARAMETERS


def config_from_parameters(values: dict) -> ModeManagerConfig:
    """ModeManagerConfig from the declared parameters (ParameterError on a bad value)."""
    motors = values['faults.motors']
    lists = ('faults.motors', 'faults.effectiveness', 'faults.onset_time_s')
    if motors != [0] and len({len(values[name]) for name in lists}) != 1:
        raise ParameterError(
            'parameters ' + ', '.join(f"'{name}'" for name in lists) + ' must have the same '
            'length (one entry per fault), got ' + ', '.join(str(len(values[name]))
                                                             for name in lists))
    try:
        if motors == [0]:
            faults = ()
        else:
            faults = scheduled_faults_from_lists(
                motors, values['faults.effectiveness'], values['faults.onset_time_s'])
        return ModeManagerConfig(
            control_period_s=values['control_period_s'],
            detection_latency_s=values['detection_latency_s'],
            failure_effectiveness_threshold=values['failure_effectiveness_threshold'],
            scheduled_faults=tuple(faults),
            start_mode=FlightModeId[values['start_mode'].upper()],
            initial_failed_motor=values['initial_failed_motor'],
            touchdown_height_m=values['touchdown_height_m'],
            touchdown_speed_mps=values['touchdown_speed_mps'],
            touchdown_dwell_s=values['touchdown_dwell_s'],
            ground_height_m=values['ground_height_m'],
            disarm_delay_s=values['disarm_delay_s'],
            odometry_timeout_periods=values['odometry_timeout_periods'],
            max_position_jump_m=values['max_position_jump_m'],
            max_velocity_jump_mps=values['max_velocity_jump_mps'],
            failsafe_disarm_s=values['failsafe_disarm_s'] or math.inf,
            faults_annunciated=values['faults_annunciated'],
            detector=_detector_config(values),
            detector_min_height_m=values['detector_min_height_m'])
    except ValueError as error:
        raise ParameterError(str(error)) from None


def _detector_config(values: dict) -> FailureDetectorConfig | None:
    if not values['detector.enabled']:
        return None
    fields = {k: v for k, v in section(values, 'detector').items() if k != 'enabled'}
    return config_from_mapping(fields, section(values, 'vehicle'), values['control_period_s'])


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

    def _on_controller_state(self, message) -> None:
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
        self._config = config_from_parameters(values)
        self._core = ModeManager(self._config)
        self._period_ns = round(self._config.control_period_s * 1e9)
        self._lookahead = values['lookahead_periods']
        self._last_stamp_ns: int | None = None
        self.skipped_heartbeats = 0  # heartbeats stepped without their odometry
        self._touchdown_reported = False
        self._mode_pub = self.create_publisher(FlightMode, topics.FLIGHT_MODE,
                                               topics.QOS_LATCHED_STREAM)
        self._fault_pub = self.create_publisher(MotorFault, topics.FAULT_INJECTED,
                                                topics.QOS_LATCHED_LIST)
        # Every control period: the odometry in, the heartbeat out, as CDR bytes (conversions).
        self.create_subscription(Odometry, topics.ODOMETRY, self._on_odometry,
                                 topics.QOS_STREAM, raw=True)
        self.create_subscription(Touchdown, topics.TOUCHDOWN, self._on_touchdown,
                                 topics.QOS_LATCHED)
        self.create_service(InjectFault, topics.INJECT_FAULT_SERVICE, self._on_inject)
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

    def _on_touchdown(self, _message: Touchdown) -> None:
        self._touchdown_reported = True

    def _on_odometry(self, message: Odometry | bytes) -> None:
        try:
            sample = odometry_sample(message)
            stamp_ns = sample.stamp_ns
            odometry = OdometrySample(sample.time_s, tuple(sample.position_m),
                                      tuple(sample.velocity_mps),
                                      tuple(sample.orientation_wxyz),
                                      tuple(sample.angular_velocity_rad_s))
        except InvalidMessageError as error:
            if error.stamp_ns is None:
                # no stamp to step on: the stale-odometry failsafe covers a stream of these
                self.get_logger().warning(f'odometry ignored: {error}',
                                          throttle_duration_sec=1.0)
                return
            self.get_logger().warning(f'invalid odometry: {error}', throttle_duration_sec=1.0)
            stamp_ns = error.stamp_ns
            nan = (math.nan,) * 3
            odometry = OdometrySample(stamp_ns * 1e-9, nan, nan)
        self._take_odometry(stamp_ns, odometry)

    def _handle_odometry(self, stamp_ns: int, odometry: OdometrySample,
                         command: RotorCommandSample | None) -> None:
        """Step the core on one odometry (the heartbeats it owes, then its own)."""
        target_ns = stamp_ns + self._lookahead * self._period_ns
        if self._last_stamp_ns is None:  # the first odometry: heartbeats from its stamp on
            for ahead in range(self._lookahead + 1):
                self._step_and_publish(stamp_ns + ahead * self._period_ns, odometry)
            return
        # Every period gets its heartbeat: stamps this odometry skipped over (the odometry
        # they were owed on never came) are stepped without odometry, as a lost sample, and
        # said. Without them the controller would wait for a heartbeat that never comes.
        missing_ns = self._last_stamp_ns + (1 - self._lookahead) * self._period_ns
        missing_s = missing_ns * 1e-9
        skipped = self._step_without_odometry(target_ns)
        if skipped:
            self.skipped_heartbeats += skipped
            self.get_logger().warning(
                f'odometry for t = {missing_s:.3f} s never came before t = '
                f'{stamp_ns * 1e-9:.3f} s: {skipped} heartbeat(s) stepped without it '
                f'({self.skipped_heartbeats} so far)')
        self._step_and_publish(target_ns, odometry, command)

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
        if self._last_stamp_ns is None:
            return
        now_ns = self.get_clock().now().nanoseconds
        if now_ns - self._last_stamp_ns >= 2 * self._period_ns:
            due_ns = (now_ns // self._period_ns + 1) * self._period_ns
            self._step_without_odometry(due_ns + self._period_ns)

    def _step_without_odometry(self, until_ns: int) -> int:
        """Step every stamp after the last heartbeat and before until_ns without odometry.

        The one way a heartbeat is published for a period whose odometry did not come (the
        real-time timer and an odometry that skipped stamps); the number of stamps stepped.
        """
        owed = range(self._last_stamp_ns + self._period_ns, until_ns, self._period_ns)
        for stamp_ns in owed:
            self._step_and_publish(stamp_ns, None)
        return len(owed)

    def _step_and_publish(self, stamp_ns: int, odometry: OdometrySample | None,
                          command: RotorCommandSample | None = None) -> None:
        if self._last_stamp_ns is not None and stamp_ns <= self._last_stamp_ns:
            return
        status = self._core.step(stamp_ns * 1e-9, odometry, self._touchdown_reported,
                                 command)
        self._last_stamp_ns = stamp_ns
        if odometry is not None and status.detector is not None:
            self._detector_pub.publish(failure_detector_state_cdr(
                round(odometry.time_s * NS_PER_S), status.detector,
                not self._config.faults_annunciated))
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
        transition_ns = round(max(0.0, status.transition_time_s) * NS_PER_S) \
            if math.isfinite(status.transition_time_s) else None
        self._mode_pub.publish(flight_mode_cdr(
            stamp_ns, status.mode, status.failed_motor, status.motors_off, status.reason,
            status.detail, transition_ns))

    def _on_inject(self, request: InjectFault.Request,
                   response: InjectFault.Response) -> InjectFault.Response:
        # "Now" in the graph's time: the step the last heartbeat was stamped for (the wall
        # clock would be wrong without use_sim_time).
        now_s = (self._last_stamp_ns or 0) * 1e-9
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


def main(args: list[str] | None = None) -> int:
    return spin_node(ModeManagerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
