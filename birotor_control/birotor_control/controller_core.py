"""The controller node's step, without ROS: samples in, command and ControllerState out.

One implementation for the node (controller_node.py, which adds the message plumbing and the
input synchronisation) and for the in-process engine. A step takes the odometry sample of t_k
(or None), the setpoint and the flight-mode heartbeat for t_k (birotor_msgs_py.samples),
converts state and reference into the paper's frame (frames.py, the one conversion), runs
`FlightControlSupervisor.step` and returns the rotor speeds with the fields of
birotor_msgs/ControllerState. Odometry whose position jumps implausibly from the last valid
sample is refused before it reaches the law (`check_odometry`). A step's setpoint and mode
are looked up by its stamp in `StepInputs`, the latest older one when that stamp has none.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
import math
import time
from typing import Any, Generic, TypeVar

import numpy as np

from birotor_control.frames import (
    paper_reference_from_rep103,
    paper_state_from_rep103,
    yaw_paper_from_odom,
)
from birotor_control.mode_manager import FlightModeId
from birotor_control.odometry_check import odometry_jump
from birotor_control.supervisor import (
    FlightControlSupervisor,
    InputStatus,
    ModeInput,
    StepResult,
)
from birotor_msgs_py.samples import (
    WORLD_FRAME,
    FlightModeSample,
    OdometrySample,
    SetpointSample,
)
from birotor_node_kit.stamps import split_nanoseconds

#: How far back (control periods before the newest input) a setpoint or mode is kept: the
#: controller's fallback to the latest older input reaches no further.
INPUT_HISTORY_PERIODS = 100

_Input = TypeVar('_Input')


class StepInputs(Generic[_Input]):
    """The setpoints (or flight modes) by stamp for the step that needs them: the one stamped
    like the step, else the latest older one; those more than INPUT_HISTORY_PERIODS before
    the stamp just added are dropped. Kept in stamp order (an input that arrives out of
    order is sorted in), so that dropping takes the oldest first."""

    def __init__(self, control_period_s: float) -> None:
        self._items: dict[int, _Input] = {}
        self._window_ns = INPUT_HISTORY_PERIODS * round(control_period_s * 1e9)

    def add(self, stamp_ns: int, item: _Input) -> None:
        """Keep item under stamp_ns (replacing one of the same stamp) and drop the old ones."""
        items = self._items
        out_of_order = bool(items) and stamp_ns not in items and stamp_ns < next(
            reversed(items))
        items[stamp_ns] = item
        if out_of_order:
            self._items = items = dict(sorted(items.items()))
        older_than = stamp_ns - self._window_ns
        while items:
            oldest = next(iter(items))
            if oldest >= older_than:
                return
            del items[oldest]

    def latest(self, stamp_ns: int) -> _Input | None:
        """The input stamped stamp_ns, else the latest older one, else None."""
        items = self._items
        if stamp_ns in items:
            return items[stamp_ns]
        older = [s for s in items if s <= stamp_ns]
        return items[max(older)] if older else None

    def __contains__(self, stamp_ns: int) -> bool:
        return stamp_ns in self._items

    def __iter__(self) -> Iterator[int]:
        """The stamps kept, oldest first."""
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)


@dataclass(frozen=True)
class ControllerStep:
    """One control period's outcome: the supervisor's result, the law's compute time [s],
    and why the law refused the state, if it did (the step then holds)."""

    result: StepResult
    compute_s: float
    refusal: str | None = None


class ControllerCore:
    """The controller's per-period logic around FlightControlSupervisor (module docstring)."""

    def __init__(self, supervisor: FlightControlSupervisor, control_period_s: float,
                 max_position_jump_m: float) -> None:
        self.supervisor = supervisor
        self._period_ns = round(control_period_s * 1e9)
        self._max_jump_m = max_position_jump_m
        self._last_valid: OdometrySample | None = None

    def check_odometry(self, sample: OdometrySample) -> str | None:
        """None and the sample kept as the last valid one, or why it is refused: a position
        jump from the last valid sample above max_position_jump_m per elapsed period."""
        if self._last_valid is not None:
            periods = (sample.stamp_ns - self._last_valid.stamp_ns) // self._period_ns
            why = odometry_jump(periods, sample.position_m, self._last_valid.position_m,
                                self._max_jump_m)
            if why is not None:
                return why
        self._last_valid = sample
        return None

    def step(self, stamp_ns: int, sample: OdometrySample | None,
             setpoint: SetpointSample | None, mode: FlightModeSample | None,
             status: InputStatus) -> ControllerStep:
        """The step for t = stamp_ns: sample None = no valid odometry this period (status says
        why); setpoint / mode None = none received yet (the step then holds / DISARMED)."""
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
        mode_input = mode_input_of(mode)
        refusal = None
        started = time.perf_counter()
        try:
            yaw_reference = yaw_paper_from_odom(setpoint.yaw_rad) if setpoint else 0.0
            result = self.supervisor.step(stamp_ns * 1e-9, state, reference, yaw_reference,
                                          mode_input, status)
        except ValueError as error:
            refusal = str(error)
            result = self.supervisor.step(stamp_ns * 1e-9, None, None, 0.0, mode_input,
                                          InputStatus.ODOMETRY_INVALID)
        return ControllerStep(result, time.perf_counter() - started, refusal)


def mode_input_of(sample: FlightModeSample | None) -> ModeInput:
    """The supervisor's view of FlightMode; without one yet, nothing flies (DISARMED)."""
    if sample is None:
        return ModeInput(FlightModeId.DISARMED)
    return ModeInput(FlightModeId(sample.mode), sample.failed_motor, sample.motors_off)


@dataclass(slots=True)
class ControllerStateNumbers:
    """The numbers of birotor_msgs/ControllerState a step fills (angles in the paper's
    convention, position_error in odom), as Python values."""

    law: int
    controlled_axis: int
    position_error: list[float]
    position_error_norm: float
    desired_angle: float
    angle_error: float
    roll: float
    pitch: float
    yaw_rate: float
    thrust: float
    alpha: float
    lyapunov_derivative: float
    rotor_speed_command: list[float]
    saturated: list[bool]
    input_status: int


def controller_state_numbers(result: StepResult) -> ControllerStateNumbers:
    """The ControllerState numbers of a step's result."""
    error = np.asarray(result.position_error_m, dtype=float).tolist()
    return ControllerStateNumbers(
        law=int(result.law), controlled_axis=int(result.controlled_axis),
        position_error=error,
        position_error_norm=math.sqrt(error[0] * error[0] + error[1] * error[1]
                                      + error[2] * error[2]),
        desired_angle=float(result.desired_angle_rad), angle_error=float(result.angle_error_rad),
        roll=float(result.roll_rad), pitch=float(result.pitch_rad),
        yaw_rate=float(result.yaw_rate_rad_s), thrust=float(result.thrust_n),
        alpha=float(result.alpha_mps2), lyapunov_derivative=float(result.lyapunov_derivative),
        rotor_speed_command=np.asarray(result.rotor_speeds_rad_s, dtype=float).tolist(),
        saturated=[bool(v) for v in result.saturated], input_status=int(result.input_status))


def controller_state_fields(stamp_ns: int, result: StepResult,
                            compute_s: float) -> dict[str, Any]:
    """birotor_msgs/ControllerState of a step as {field path: value} (what the node
    serialises)."""
    sec, nanosec = split_nanoseconds(stamp_ns)
    n = controller_state_numbers(result)
    error, speeds, saturated = n.position_error, n.rotor_speed_command, n.saturated
    return {
        'header.stamp.sec': sec, 'header.stamp.nanosec': nanosec,
        'header.frame_id': WORLD_FRAME, 'law': n.law, 'controlled_axis': n.controlled_axis,
        'position_error.x': error[0], 'position_error.y': error[1],
        'position_error.z': error[2], 'position_error_norm': n.position_error_norm,
        'desired_angle': n.desired_angle, 'angle_error': n.angle_error, 'roll': n.roll,
        'pitch': n.pitch, 'yaw_rate': n.yaw_rate, 'thrust': n.thrust, 'alpha': n.alpha,
        'lyapunov_derivative': n.lyapunov_derivative,
        **{f'rotor_speed_command[{i}]': v for i, v in enumerate(speeds)},
        **{f'saturated[{i}]': v for i, v in enumerate(saturated)},
        'any_saturated': any(saturated), 'input_status': n.input_status,
        'compute_time': float(compute_s) if math.isfinite(compute_s) else 0.0}
