"""ROS 2 node of the flight controller; the laws and their selection are in the core.

One command per control period, driven by the measured odometry of that period (t_k): the
node converts odometry and setpoint into the paper's frame (frames.py, the one conversion),
calls `FlightControlSupervisor.step`, and publishes the rotor speeds
(std_msgs/Float64MultiArray, 4 values, rad/s, motor 1..4) and birotor_msgs/ControllerState.

Input synchronisation (`input_sync`):
* 'exact' (lock-step scenarios): the step for t_k uses the setpoint and flight mode stamped
  t_k, which the planner and mode manager publish one period ahead; the node waits for them,
  so a run is deterministic. If they do not come within `input_sync_timeout_s` of wall time
  the step runs with the latest ones and the fallback is logged and counted.
* 'latest' (by hand, real time): the latest setpoint and mode.
Bad input never reaches the law: non-finite or implausibly jumping odometry is rejected and
the supervisor holds the last valid command for a bounded time; in real time a sim-time timer
notices stale odometry (no message for `odometry_timeout_periods`) and does the same.
"""

from __future__ import annotations

from dataclasses import asdict
import math
import time

from nav_msgs.msg import Odometry
import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from birotor_control.birotor_law import BirotorController
from birotor_control.frames import (
    paper_reference_from_rep103,
    paper_state_from_rep103,
    yaw_paper_from_odom,
)
from birotor_control.mode_manager import FlightModeId
from birotor_control.momentum_law import LqrWeights, MomentumAwareController
from birotor_control.params import BirotorGains, ModelParams, NominalGains
from birotor_control.supervisor import (
    FlightControlSupervisor,
    InputStatus,
    LawId,
    ModeInput,
    StepResult,
)
from birotor_msgs.msg import ControllerState, FlightMode, TrajectorySetpoint
from birotor_msgs_py import topics
from birotor_msgs_py.conversions import (
    FlightModeSample,
    InvalidMessageError,
    OdometrySample,
    SetpointSample,
    flight_mode_sample,
    odometry_sample,
    rotor_speed_cdr,
    setpoint_sample,
)
from birotor_msgs_py.executor import set_passive
from birotor_msgs_py.node_support import (
    STAMP_PARAMETERS,
    ParameterError,
    ParameterSpec,
    StampCheck,
    dataclass_parameter_table,
    declare_parameters,
    log_at_exit,
    section,
    spin_node,
    timing_samples,
    uses_sim_time,
)
from birotor_msgs_py.stamps import split_nanoseconds
from birotor_msgs_py.vehicle import vehicle_parameter_table
from birotor_msgs_py.wire import Codec

_BIROTOR_DESCRIPTIONS = {
    'k_pz': ('altitude proportional gain (8)', '1/s^2'),
    'k_dz': ('altitude derivative gain (8)', '1/s'),
    'k_iz': ('altitude integral gain (paper Sec. IV-A: 0.01)', '1/s^3'),
    'k_b': ('backstepping gain (13), (16)', '1/s'),
    'k_v': ('planar virtual-velocity gain (14)', '1/s'),
    'k_ptheta': ('controlled-angle proportional gain (19)', '1/s^2'),
    'k_dtheta': ('controlled-angle derivative gain (19), on the error rate', '1/s'),
    'k_itheta': ('controlled-angle integral gain (paper Sec. IV-A: 100)', '1/s^3'),
    'control_period_s': ('sample time of the law', 's'),
    'filter_cutoff_rad_s': ('desired-angle second-order filter: natural frequency (not in '
                            'the paper)', 'rad/s'),
    'filter_damping': ('desired-angle filter: damping ratio', ''),
    'max_tilt_rad': ('bound on the desired angle', 'rad'),
    'min_vertical_accel_mps2': ('least upward acceleration demand kept in (7)', 'm/s^2'),
    'roll_aware_thrust': ('thrust from the controllable components with the measured roll '
                          "(True) or the paper's (7a) (False)", ''),
    'exact_xi_derivative': ('keep the psi_dot term of d(xi)/dt that (16) neglects', ''),
    'integral_limit': ('clamp of each integrator state', ''),
}
_NOMINAL_DESCRIPTIONS = {
    'position_gain': ('nominal law: position gain per unit mass', '1/s^2'),
    'velocity_gain': ('nominal law: velocity gain per unit mass', '1/s'),
    'position_integral_gain': ('nominal law: position integral gain', '1/s^3'),
    'integral_limit_m_s': ('nominal law: integrator clamp', 'm s'),
    'attitude_gain': ('nominal law: attitude gains per unit inertia (x, y, z)', '1/s^2'),
    'angular_rate_gain': ('nominal law: rate gains per unit inertia (x, y, z)', '1/s'),
    'max_tilt_rad': ('nominal law: tilt bound', 'rad'),
    'control_period_s': ('nominal law: sample time', 's'),
}

NODE_PARAMETERS = (
    ParameterSpec('control_period_s', 0.01, 'control period', 's', 1e-3, 0.1),
    ParameterSpec('emergency_law', 'paper',
                  "birotor law: 'paper' (backstepping, Lippiello et al.) or 'momentum' "
                  '(momentum-aware reduced-attitude LQR)', choices=('paper', 'momentum')),
    ParameterSpec('input_sync', 'latest',
                  "'exact': wait for the setpoint and mode of each step (lock-step); "
                  "'latest': use the latest ones", choices=('exact', 'latest')),
    ParameterSpec('input_sync_timeout_s', 1.0,
                  "'exact' sync: wall time to wait before using the latest inputs", 's', 1e-3,
                  60.0),
    ParameterSpec('odometry_timeout_periods', 5,
                  'odometry is stale after this many periods without a message', '', 1, 1000),
    ParameterSpec('hold_last_command_s', 0.1,
                  'without valid odometry, hold the last command this long, then descend '
                  'blind', 's', 0.0, 10.0),
    ParameterSpec('max_position_jump_m', 0.5,
                  'odometry whose position jumps more than this per period is rejected', 'm',
                  1e-3, 100.0),
)


_MAX_LOOKAHEAD_PERIODS = 10  # the range of the mode manager's and planner's lookahead_periods

_MOMENTUM_DESCRIPTIONS = {
    'rate_max_rad_s': ('momentum law: LQR weight, acceptable tilting body rate', 'rad/s'),
    'direction_max': ('momentum law: LQR weight, acceptable thrust-direction error', ''),
    'torque_max_n_m': ('momentum law: LQR weight, acceptable controlled torque', 'N m'),
    'k_p_xy': ('momentum law: planar position gain', '1/s^2'),
    'k_d_xy': ('momentum law: planar velocity gain', '1/s'),
    'yaw_friction_n_m_s': ('momentum law design model: F_o,z (sets the spin rate)', 'N m s'),
    'tilt_friction_n_m_s': ('momentum law design model: F_o,x, F_o,y', 'N m s'),
    'gyroscopic_setting': ("momentum law design model: rotor-momentum sign ('consistent' "
                           "for a real vehicle, 'paper' to match the paper's simulation)", ''),
}


def _law_factory(name: str, momentum: dict):
    """(law id, constructor with BirotorController's signature) of an emergency law."""
    if name == 'paper':
        return LawId.BIROTOR_PAPER, BirotorController
    weights = LqrWeights.from_mapping(momentum)

    def make(model: ModelParams, gains: BirotorGains, failed_motor: int):
        return MomentumAwareController(model, gains, failed_motor, weights)
    return LawId.BIROTOR_LQR, make


class ControllerNode(Node):
    """Thin wrapper of birotor_control.supervisor.FlightControlSupervisor."""

    def __init__(self, **node_options) -> None:
        """node_options go to rclpy's Node (context, parameter_overrides, ...)."""
        super().__init__('controller', **node_options)
        table = (vehicle_parameter_table(asdict(ModelParams()))
                 + dataclass_parameter_table('birotor', BirotorGains(), _BIROTOR_DESCRIPTIONS)
                 + dataclass_parameter_table('nominal', NominalGains(), _NOMINAL_DESCRIPTIONS)
                 + dataclass_parameter_table('momentum', LqrWeights(), _MOMENTUM_DESCRIPTIONS)
                 + NODE_PARAMETERS + STAMP_PARAMETERS)
        values = declare_parameters(self, table)
        self._stamps = StampCheck(self, values)
        try:
            self._model = ModelParams.from_mapping(section(values, 'vehicle'))
            birotor_gains = BirotorGains.from_mapping(section(values, 'birotor'))
            nominal_gains = NominalGains(**section(values, 'nominal'))
            law_id, factory = _law_factory(values['emergency_law'], section(values, 'momentum'))
            self._supervisor = FlightControlSupervisor(
                self._model, birotor_gains, nominal_gains, law_id, factory,
                hold_last_command_s=values['hold_last_command_s'])
        except (ValueError, TypeError) as error:
            raise ParameterError(str(error)) from None
        self._period_ns = round(values['control_period_s'] * 1e9)
        # Setpoints and modes are stamped up to the mode manager's lookahead ahead (at most
        # its range, 10 periods): allowed on top of the stamp tolerance.
        self._inputs_ahead_ns = _MAX_LOOKAHEAD_PERIODS * self._period_ns
        self._exact = values['input_sync'] == 'exact'
        self._sync_timeout_s = values['input_sync_timeout_s']
        self._stale_ns = values['odometry_timeout_periods'] * self._period_ns
        self._max_jump_m = values['max_position_jump_m']
        self._setpoints: dict[int, SetpointSample] = {}
        self._modes: dict[int, FlightModeSample] = {}
        self._pending: OdometrySample | None = None
        self._pending_since = 0.0
        self._last_valid: OdometrySample | None = None
        self._last_step_ns: int | None = None
        self.sync_fallbacks = 0
        self.rejected_odometry = 0
        self.compute_times_s = timing_samples()
        self.input_waits_s = timing_samples()

        self._command_pub = self.create_publisher(
            Float64MultiArray, topics.ROTOR_SPEEDS_COMMAND, topics.QOS_STREAM)
        self._state_pub = self.create_publisher(
            ControllerState, topics.CONTROLLER_STATE, topics.QOS_STREAM)
        # The three inputs of a step are taken as raw CDR and read by birotor_msgs_py.conversions
        # (a few us instead of rclpy's 20-40 us message conversion, every control period).
        self.create_subscription(Odometry, topics.ODOMETRY, self._on_odometry, topics.QOS_STREAM,
                                 raw=True)
        # The setpoint and the mode of a step come before its odometry (they are stamped ahead):
        # in exact sync they wake the node only while a step waits for them (set_passive).
        self._step_inputs = [
            self.create_subscription(TrajectorySetpoint, topics.TRAJECTORY_SETPOINT,
                                     self._on_setpoint, topics.QOS_STREAM, raw=True),
            self.create_subscription(FlightMode, topics.FLIGHT_MODE, self._on_mode,
                                     topics.QOS_LATCHED_STREAM, raw=True)]
        self._inputs_wake(not self._exact)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.01, self._on_sync_watchdog, clock=steady)
        if uses_sim_time(self):
            # Staleness is in sim time, polled on the wall clock: a sim-time timer of one
            # period fires at every /clock tick, an extra wake-up per step of the lock-step
            # graph where odometry never stops (measured: 12 % of the graph's CPU with the
            # mode manager's twin). In real time both run at the same rate.
            self.create_timer(values['control_period_s'], self._on_stale_watchdog,
                              clock=steady)
        self.get_logger().info(
            f"controller ready: emergency law '{values['emergency_law']}', input sync "
            f"'{values['input_sync']}'")

    # ---- inputs ---------------------------------------------------------------------------
    def _on_setpoint(self, message: TrajectorySetpoint | bytes) -> None:
        self._store_step_input(self._setpoints, setpoint_sample, 'setpoint', message)

    def _on_mode(self, message: FlightMode | bytes) -> None:
        self._store_step_input(self._modes, _known_flight_mode, 'flight mode', message)

    def _store_step_input(self, table: dict, read, name: str, message) -> None:
        """Keep a step's setpoint or mode by its stamp (the last 100 periods), try the step."""
        try:
            sample = read(message)
        except InvalidMessageError as error:
            self.get_logger().error(f'{name} rejected: {error}', throttle_duration_sec=1.0)
            return
        if self._stamps.refuses(sample.stamp_ns, name, self._inputs_ahead_ns):
            return  # it would prune the table of every real input
        table[sample.stamp_ns] = sample
        _prune(table, sample.stamp_ns - 100 * self._period_ns)
        self._try_pending()

    def _on_odometry(self, message: Odometry | bytes) -> None:
        try:
            sample = odometry_sample(message)
            if self._stamps.refuses(sample.stamp_ns, 'odometry'):
                return  # a stamp off the clock steps nothing (nor the stale watchdog's time)
            if self._last_valid is not None:
                periods = max(1, (sample.stamp_ns - self._last_valid.stamp_ns)
                              // self._period_ns)
                jump = float(np.linalg.norm(sample.position_m - self._last_valid.position_m))
                if jump > self._max_jump_m * periods:
                    raise InvalidMessageError(
                        f'position jumped {jump:.3f} m in {periods} period(s)', sample.stamp_ns)
        except InvalidMessageError as error:
            self.rejected_odometry += 1
            self.get_logger().error(f'odometry rejected ({self.rejected_odometry} so far): '
                                    f'{error}', throttle_duration_sec=1.0)
            if error.stamp_ns is None:
                return  # not even a stamp: no step for it (the stale watchdog holds if none come)
            if self._stamps.refuses(error.stamp_ns, 'odometry'):
                return
            self._run_step(error.stamp_ns, None, InputStatus.ODOMETRY_INVALID)
            return
        self._last_valid = sample
        self._pending = sample
        self._pending_since = time.monotonic()
        self._try_pending()

    def _try_pending(self, force: bool = False) -> None:
        sample = self._pending
        if sample is None:
            return
        if self._exact and not force and (sample.stamp_ns not in self._setpoints
                                          or sample.stamp_ns not in self._modes):
            self._inputs_wake(True)
            return
        if self._exact:
            self._inputs_wake(False)
        self._pending = None
        self.input_waits_s.append(time.monotonic() - self._pending_since)
        self._run_step(sample.stamp_ns, sample, InputStatus.OK)

    def _inputs_wake(self, wake: bool) -> None:
        for subscription in self._step_inputs:
            set_passive(subscription, not wake)

    def _on_sync_watchdog(self) -> None:
        if self._pending is not None and \
                time.monotonic() - self._pending_since > self._sync_timeout_s:
            self.sync_fallbacks += 1
            self.get_logger().warning(
                f'no setpoint/mode stamped t = {self._pending.time_s:.3f} s within '
                f'{self._sync_timeout_s:g} s: using the latest ({self.sync_fallbacks} so far)')
            self._try_pending(force=True)

    def _on_stale_watchdog(self) -> None:
        now_ns = self.get_clock().now().nanoseconds
        if self._last_step_ns is None or now_ns - self._last_step_ns < self._stale_ns:
            return
        self.get_logger().error(
            f'odometry stale: none since t = {self._last_step_ns * 1e-9:.3f} s',
            throttle_duration_sec=1.0)
        self._run_step(now_ns, None, InputStatus.ODOMETRY_STALE)

    # ---- the step -------------------------------------------------------------------------
    def _latest(self, table: dict, stamp_ns: int):
        if stamp_ns in table:
            return table[stamp_ns]
        older = [s for s in table if s <= stamp_ns]
        return table[max(older)] if older else None

    def _run_step(self, stamp_ns: int, sample: OdometrySample | None,
                  status: InputStatus) -> None:
        setpoint = self._latest(self._setpoints, stamp_ns)
        mode_message = self._latest(self._modes, stamp_ns)
        mode = _mode_input(mode_message)
        state = reference = None
        if sample is not None and setpoint is not None:
            state = paper_state_from_rep103(sample.position_m, sample.velocity_mps,
                                            sample.orientation_wxyz,
                                            sample.angular_velocity_rad_s)
            reference = paper_reference_from_rep103(setpoint.position_m, setpoint.velocity_mps,
                                                    setpoint.acceleration_mps2,
                                                    setpoint.jerk_mps3)
        elif sample is not None:
            status = InputStatus.SETPOINT_STALE
        started = time.perf_counter()
        try:
            yaw_reference = yaw_paper_from_odom(setpoint.yaw_rad) if setpoint else 0.0
            result = self._supervisor.step(stamp_ns * 1e-9, state, reference, yaw_reference,
                                           mode, status)
        except ValueError as error:
            # The no-valid-state fallback: the last command for at most hold_last_command_s,
            # then a blind descent (a refused step does not renew the hold).
            self.get_logger().error(f'law refused the step: {error}; no valid state for it',
                                    throttle_duration_sec=1.0)
            result = self._supervisor.step(stamp_ns * 1e-9, None, None, 0.0, mode,
                                           InputStatus.ODOMETRY_INVALID)
        compute_s = time.perf_counter() - started
        self.compute_times_s.append(compute_s)
        if sample is not None:
            self._last_step_ns = stamp_ns
        self._command_pub.publish(rotor_speed_cdr(result.rotor_speeds_rad_s))
        self._state_pub.publish(_state_cdr(stamp_ns, result, compute_s))

    def destroy_node(self) -> None:
        times = np.asarray(self.compute_times_s)
        waits = np.asarray(self.input_waits_s)
        if waits.size:
            log_at_exit(self, (
                f'waited for the setpoint/mode after odometry on {np.mean(waits > 1e-4):.0%} '
                f'of {waits.size} steps: mean {waits.mean() * 1e6:.0f} us, p99 '
                f'{np.percentile(waits, 99) * 1e6:.0f} us'))
        if times.size:
            log_at_exit(self, (
                f'last {times.size} steps: compute time mean {times.mean() * 1e6:.0f} us, p99 '
                f'{np.percentile(times, 99) * 1e6:.0f} us, max {times.max() * 1e6:.0f} us; '
                f'sync fallbacks {self.sync_fallbacks}, rejected odometry '
                f'{self.rejected_odometry}'))
        super().destroy_node()


def _prune(table: dict, older_than: int) -> None:
    for stamp in [s for s in table if s < older_than]:
        del table[stamp]


def _known_flight_mode(message: FlightMode | bytes) -> FlightModeSample:
    """flight_mode_sample, refusing a mode number FlightMode.msg does not define."""
    sample = flight_mode_sample(message)
    if sample.mode not in FlightModeId.__members__.values():
        raise InvalidMessageError(f'unknown flight mode {sample.mode}', sample.stamp_ns)
    return sample


def _mode_input(sample: FlightModeSample | None) -> ModeInput:
    """The supervisor's view of FlightMode; without one yet, nothing flies (DISARMED)."""
    if sample is None:
        return ModeInput(FlightModeId.DISARMED)
    return ModeInput(FlightModeId(sample.mode), sample.failed_motor, sample.motors_off)


_STATE = Codec(ControllerState)


def _state_cdr(stamp_ns: int, result: StepResult, compute_s: float) -> bytes:
    """birotor_msgs/ControllerState of a step, serialized (CDR), fields by name."""
    sec, nanosec = split_nanoseconds(stamp_ns)
    error = [float(v) for v in result.position_error_m]
    speeds = [float(v) for v in result.rotor_speeds_rad_s]
    saturated = [bool(s) for s in result.saturated]
    fields = {
        'header.stamp.sec': sec, 'header.stamp.nanosec': nanosec,
        'header.frame_id': topics.WORLD_FRAME, 'law': int(result.law),
        'controlled_axis': int(result.controlled_axis),
        'position_error.x': error[0], 'position_error.y': error[1],
        'position_error.z': error[2],
        'position_error_norm': float(np.linalg.norm(result.position_error_m)),
        'desired_angle': float(result.desired_angle_rad),
        'angle_error': float(result.angle_error_rad), 'roll': float(result.roll_rad),
        'pitch': float(result.pitch_rad), 'yaw_rate': float(result.yaw_rate_rad_s),
        'thrust': float(result.thrust_n), 'alpha': float(result.alpha_mps2),
        'lyapunov_derivative': float(result.lyapunov_derivative),
        **{f'rotor_speed_command[{i}]': v for i, v in enumerate(speeds)},
        **{f'saturated[{i}]': v for i, v in enumerate(saturated)},
        'any_saturated': any(saturated), 'input_status': int(result.input_status),
        'compute_time': float(compute_s) if math.isfinite(compute_s) else 0.0}
    return _STATE.encode([fields[name] for name in _STATE.fields])


def main(args: list[str] | None = None) -> int:
    return spin_node(ControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
