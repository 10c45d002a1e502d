"""Which control law flies the vehicle, step by step, and what to do without a valid state.

Plain Python (no ROS): the controller node converts messages and calls
`FlightControlSupervisor.step` once per control period. The supervisor

* picks the command from the flight mode, for every mode and failed motor (never "the last
  command" for a mode it does not handle):

  | mode | failed motor 1..4 | no failed motor |
  | --- | --- | --- |
  | NOMINAL | four-rotor law, failed motor off | four-rotor law |
  | FAILURE_DETECTED, RECOVERY, EMERGENCY_LANDING | birotor law | four-rotor law (none known) |
  | LANDED | birotor law (on the ground) | all motors off (a four-rotor landing) |
  | DISARMED | all motors off | all motors off |

  The birotor law for a motor is built at start-up and reset at every switch, so
  integrators and the desired-angle filter start from the state at the switch;
* forces to zero every motor the mode manager switched off (defence in depth: the birotor
  law already commands them to zero);
* without a valid state (stale, non-finite or jumping odometry: the node passes None), holds
  the last valid command for at most `hold_last_command_s`, then commands a blind descent:
  the running rotors at equal speeds giving `blind_descent_thrust_fraction` of the hover
  thrust (no attitude torque), until valid odometry returns or the mode manager disarms.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
import enum
import math

import numpy as np

from birotor_control.birotor_law import BirotorController, ControlledAxis
from birotor_control.frames import PaperReference, PaperState, vector_paper_to_rep103
from birotor_control.mode_manager import FlightModeId
from birotor_control.nominal_law import NominalController
from birotor_control.params import BirotorGains, ModelParams, NominalGains


class LawId(enum.IntEnum):
    """The active law; numbers match birotor_msgs/ControllerState LAW_*."""

    NONE = 0
    NOMINAL = 1
    BIROTOR_PAPER = 2
    BIROTOR_LQR = 3


class InputStatus(enum.IntEnum):
    """Quality of the inputs of a step; numbers match ControllerState INPUT_*."""

    OK = 0
    ODOMETRY_STALE = 1
    ODOMETRY_INVALID = 2
    SETPOINT_STALE = 3


# A birotor law: constructed with (model, gains, failed_motor), then update(state, reference).
BirotorLawFactory = Callable[[ModelParams, BirotorGains, int], BirotorController]


@dataclass(frozen=True)
class ModeInput:
    """What the supervisor needs from the flight mode (birotor_msgs/FlightMode)."""

    mode: FlightModeId
    failed_motor: int = 0
    motors_off: tuple[bool, bool, bool, bool] = (False, False, False, False)


@dataclass(frozen=True)
class StepResult:
    """One control period: the command and the diagnostics of birotor_msgs/ControllerState.

    Angles are in the paper's convention (see the message); position_error_m is in odom.
    """

    rotor_speeds_rad_s: np.ndarray
    law: LawId
    controlled_axis: int  # 0 none, 1 pitch, 2 roll (ControllerState AXIS_*)
    input_status: InputStatus
    position_error_m: np.ndarray
    desired_angle_rad: float = 0.0
    angle_error_rad: float = 0.0
    roll_rad: float = 0.0
    pitch_rad: float = 0.0
    yaw_rate_rad_s: float = 0.0
    thrust_n: float = 0.0
    alpha_mps2: float = 0.0
    lyapunov_derivative: float = 0.0
    saturated: tuple[bool, bool, bool, bool] = (False, False, False, False)
    holding: bool = False


_AXIS_NUMBER = {ControlledAxis.PITCH: 1, ControlledAxis.ROLL: 2}
_MOTORS = (1, 2, 3, 4)


class FlightControlSupervisor:
    """Selects and runs the law for each control period (see the module docstring)."""

    def __init__(self, model: ModelParams, birotor_gains: BirotorGains,
                 nominal_gains: NominalGains, emergency_law: LawId = LawId.BIROTOR_PAPER,
                 birotor_law_factory: BirotorLawFactory | None = None,
                 hold_last_command_s: float = 0.1,
                 blind_descent_thrust_fraction: float = 0.9,
                 prebuild_laws: bool = True) -> None:
        """prebuild_laws: build the emergency law of every motor now (a node in real time),
        else each at its first switch (a run in-process, where a switch may take the time:
        the same law either way)."""
        if not (math.isfinite(hold_last_command_s) and hold_last_command_s >= 0.0):
            raise ValueError(f'hold_last_command_s must be >= 0, got {hold_last_command_s}')
        if not 0.0 <= blind_descent_thrust_fraction <= 1.2:
            raise ValueError('blind_descent_thrust_fraction must be in [0, 1.2], got '
                             f'{blind_descent_thrust_fraction}')
        self._model = model
        self._birotor_gains = birotor_gains
        self._nominal = NominalController(model, nominal_gains)
        self._emergency_law = emergency_law
        self._factory: BirotorLawFactory = birotor_law_factory or BirotorController
        self._hold_s = hold_last_command_s
        self._blind_fraction = blind_descent_thrust_fraction
        # One emergency law per possible failed motor, built now: building one (the momentum
        # law solves its Riccati equation) takes tens of ms, which in real time would stall
        # the loop at the worst moment, the switch. A switch only resets the law.
        self._birotor_laws = {motor: self._factory(model, birotor_gains, motor)
                              for motor in ((1, 2, 3, 4) if prebuild_laws else ())}
        self._birotor: BirotorController | None = None
        self._birotor_motor = 0
        self._active = LawId.NONE
        self._last_command = np.zeros(4)
        self._last_valid_time_s: float | None = None

    def step(self, t_s: float, state: PaperState | None, reference: PaperReference | None,
             yaw_reference_paper_rad: float, mode: ModeInput,
             input_status: InputStatus = InputStatus.OK) -> StepResult:
        """One control period at time t_s (s). state None = no valid state this period."""
        birotor = mode.failed_motor in _MOTORS
        if mode.mode == FlightModeId.DISARMED or (
                mode.mode == FlightModeId.LANDED and not birotor):
            # Disarmed, or landed on four rotors: on the ground, every motor off.
            self._active = LawId.NONE
            self._last_command = np.zeros(4)
            return StepResult(np.zeros(4), LawId.NONE, 0, input_status, np.zeros(3))
        if state is None or reference is None:
            return self._without_state(t_s, mode, input_status)
        if mode.mode == FlightModeId.NOMINAL or not birotor:
            # NOMINAL, or a birotor mode that names no failed motor: no failure is known,
            # so the four-rotor law flies (the motors switched off stay off).
            result = self._nominal_step(state, reference, yaw_reference_paper_rad, mode,
                                        input_status)
        else:
            result = self._birotor_step(state, reference, mode, input_status)
        self._last_valid_time_s = t_s  # only once a law gave a command for this state
        self._last_command = result.rotor_speeds_rad_s
        return result

    # ---- laws ---------------------------------------------------------------------------
    def _nominal_step(self, state: PaperState, reference: PaperReference, yaw_ref: float,
                      mode: ModeInput, input_status: InputStatus) -> StepResult:
        if self._active != LawId.NOMINAL:
            self._active = LawId.NOMINAL
        out = self._nominal.update(state, reference, yaw_ref)
        return StepResult(
            _apply_motors_off(out.rotor_speeds_rad_s, mode.motors_off), LawId.NOMINAL, 0,
            input_status,
            vector_paper_to_rep103(reference.p_d - state.p),
            roll_rad=float(state.eta[0]), pitch_rad=float(state.eta[1]),
            yaw_rate_rad_s=float(state.eta_dot[2]), thrust_n=float(out.thrust_n),
            saturated=tuple(map(bool, out.saturated)))

    def _birotor_step(self, state: PaperState, reference: PaperReference, mode: ModeInput,
                      input_status: InputStatus) -> StepResult:
        if self._birotor is None or self._birotor_motor != mode.failed_motor \
                or self._active not in (LawId.BIROTOR_PAPER, LawId.BIROTOR_LQR):
            if mode.failed_motor not in self._birotor_laws:
                self._birotor_laws[mode.failed_motor] = self._factory(
                    self._model, self._birotor_gains, mode.failed_motor)
            self._birotor = self._birotor_laws[mode.failed_motor]
            self._birotor.reset()
            self._birotor_motor = mode.failed_motor
            self._active = self._emergency_law
        out = self._birotor.update(state, reference)
        return StepResult(
            _apply_motors_off(out.rotor_speeds_rad_s, mode.motors_off), self._active,
            _AXIS_NUMBER[out.controlled_axis], input_status,
            vector_paper_to_rep103(out.position_error_m),
            desired_angle_rad=float(out.desired_angle_rad),
            angle_error_rad=float(out.angle_error_rad), roll_rad=float(state.eta[0]),
            pitch_rad=float(state.eta[1]), yaw_rate_rad_s=float(state.eta_dot[2]),
            thrust_n=float(out.thrust_n), alpha_mps2=float(out.alpha_mps2),
            lyapunov_derivative=float(out.lyapunov_derivative),
            saturated=tuple(map(bool, out.saturated)))

    def _without_state(self, t_s: float, mode: ModeInput,
                       input_status: InputStatus) -> StepResult:
        """Hold the last valid command for a bounded time, then descend blind."""
        zero = np.zeros(3)
        held_for = math.inf if self._last_valid_time_s is None else t_s - self._last_valid_time_s
        if held_for <= self._hold_s:
            return StepResult(self._last_command.copy(), self._active, 0, input_status, zero,
                              holding=True)
        running = [not off for off in mode.motors_off]
        if mode.mode != FlightModeId.NOMINAL and not any(mode.motors_off):
            running = [True] * 4
        count = sum(running)
        if count == 0 or self._last_valid_time_s is None:
            # Never had a valid state: nothing is known, command nothing.
            return StepResult(np.zeros(4), LawId.NONE, 0, input_status, zero, holding=True)
        hover_thrust = self._model.mass_kg * self._model.gravity_mps2
        per_rotor = self._blind_fraction * hover_thrust / count
        speed = min(math.sqrt(per_rotor / self._model.thrust_coefficient),
                    self._model.max_rotor_speed_rad_s)
        speeds = np.array([speed if r else 0.0 for r in running])
        self._last_command = speeds
        return StepResult(speeds, self._active, 0, input_status, zero, holding=True)


def _apply_motors_off(speeds: np.ndarray, motors_off: Sequence[bool]) -> np.ndarray:
    """A copy of the law's speeds with every motor the mode manager switched off at zero."""
    out = np.array(speeds, dtype=float)
    for i, off in enumerate(motors_off):
        if off:
            out[i] = 0.0
    return out


