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

from collections.abc import Callable
import time
from typing import TypeVar

from nav_msgs.msg import Odometry
import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from birotor_control.controller_core import (
    ControllerCore,
    StepInputs,
    controller_state_fields,
)
from birotor_control.controller_parameters import PARAMETERS, supervisor_from_parameters
from birotor_control.mode_manager import FlightModeId
from birotor_control.supervisor import InputStatus, StepResult
from birotor_msgs.msg import ControllerState, FlightMode, TrajectorySetpoint
from birotor_msgs_py import topics
from birotor_msgs_py.conversions import (
    flight_mode_sample,
    odometry_sample,
    rotor_speed_cdr,
    setpoint_sample,
)
from birotor_msgs_py.samples import (
    FlightModeSample,
    InvalidMessageError,
    OdometrySample,
    SetpointSample,
)
from birotor_node_kit.executor import set_passive
from birotor_node_kit.node_support import (
    StampCheck,
    declare_parameters,
    log_at_exit,
    spin_node,
    timing_samples,
    uses_sim_time,
)
from birotor_node_kit.shared_parameters import MAX_LOOKAHEAD_PERIODS
from birotor_node_kit.wire import Codec

_Message = TypeVar('_Message')
_Sample = TypeVar('_Sample', SetpointSample, FlightModeSample)


class ControllerNode(Node):
    """Thin wrapper of birotor_control.supervisor.FlightControlSupervisor."""

    def __init__(self, **node_options) -> None:
        """node_options go to rclpy's Node (context, parameter_overrides, ...)."""
        super().__init__('controller', **node_options)
        values = declare_parameters(self, PARAMETERS)
        self._stamps = StampCheck(self, values)
        self._model, supervisor = supervisor_from_parameters(values)
        self._core = ControllerCore(supervisor, values['control_period_s'],
                                    values['max_position_jump_m'])
        self._period_ns = round(values['control_period_s'] * 1e9)
        # Setpoints and modes are stamped up to the mode manager's lookahead ahead (at most
        # its range, 10 periods): allowed on top of the stamp tolerance.
        self._inputs_ahead_ns = MAX_LOOKAHEAD_PERIODS * self._period_ns
        self._exact = values['input_sync'] == 'exact'
        self._sync_timeout_s = values['input_sync_timeout_s']
        self._stale_ns = values['odometry_timeout_periods'] * self._period_ns
        self._setpoints: StepInputs[SetpointSample] = StepInputs(values['control_period_s'])
        self._modes: StepInputs[FlightModeSample] = StepInputs(values['control_period_s'])
        self._pending: OdometrySample | None = None
        self._pending_since = 0.0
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

    def _store_step_input(self, table: StepInputs[_Sample],
                          read: Callable[[_Message], _Sample], name: str,
                          message: _Message) -> None:
        """Keep a step's setpoint or mode by its stamp (StepInputs), try the step."""
        try:
            sample = read(message)
        except InvalidMessageError as error:
            self.get_logger().error(f'{name} rejected: {error}', throttle_duration_sec=1.0)
            return
        if self._stamps.refuses(sample.stamp_ns, name, self._inputs_ahead_ns):
            return  # it would prune the table of every real input
        table.add(sample.stamp_ns, sample)
        self._try_pending()

    def _on_odometry(self, message: Odometry | bytes) -> None:
        try:
            sample = odometry_sample(message)
            if self._stamps.refuses(sample.stamp_ns, 'odometry'):
                return  # a stamp off the clock steps nothing (nor the stale watchdog's time)
            problem = self._core.check_odometry(sample)
            if problem is not None:
                raise InvalidMessageError(problem, sample.stamp_ns)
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
    def _run_step(self, stamp_ns: int, sample: OdometrySample | None,
                  status: InputStatus) -> None:
        setpoint = self._setpoints.latest(stamp_ns)
        mode_message = self._modes.latest(stamp_ns)
        step = self._core.step(stamp_ns, sample, setpoint, mode_message, status)
        if step.refusal is not None:
            # The no-valid-state fallback: the last command for at most hold_last_command_s,
            # then a blind descent (a refused step does not renew the hold).
            self.get_logger().error(f'law refused the step: {step.refusal}; no valid state '
                                    'for it',
                                    throttle_duration_sec=1.0)
        result, compute_s = step.result, step.compute_s
        self.compute_times_s.append(compute_s)
        if sample is not None:
            self._last_step_ns = stamp_ns
        self._command_pub.publish(rotor_speed_cdr(result.rotor_speeds_rad_s))
        self._state_pub.publish(_state_cdr(stamp_ns, result, compute_s))

    def destroy_node(self) -> None:
        """Log the step statistics once, then destroy the node."""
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


def _known_flight_mode(message: FlightMode | bytes) -> FlightModeSample:
    """flight_mode_sample, refusing a mode number FlightMode.msg does not define."""
    sample = flight_mode_sample(message)
    if sample.mode not in FlightModeId.__members__.values():
        raise InvalidMessageError(f'unknown flight mode {sample.mode}', sample.stamp_ns)
    return sample


_STATE = Codec(ControllerState)


def _state_cdr(stamp_ns: int, result: StepResult, compute_s: float) -> bytes:
    """birotor_msgs/ControllerState of a step, serialized (CDR), fields by name."""
    fields = controller_state_fields(stamp_ns, result, compute_s)
    return _STATE.encode([fields[name] for name in _STATE.fields])


def main(args: list[str] | None = None) -> int:
    """``ros2 run birotor_control controller``: spin the node until Ctrl-C; the exit code."""
    return spin_node(ControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
