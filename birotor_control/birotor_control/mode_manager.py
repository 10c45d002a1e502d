"""
Fault injector and flight-mode state machine of the birotor flight software (no ROS imports).

Lippiello, Ruggiero, Serra (2014) assume that "the failure has been already detected in the
system, the controller has been already switched to the emergency landing modality and such
trajectory has been already planned" (Sec. I). This module is that assumed part: it releases
motor faults to the simulator, detects them (with a configured latency), switches the mode,
turns off the motor opposite to the failed one (Sec. II: a failure of 2 or 4 turns off 2 and 4;
Remark 1: 1 or 3 turns off 1 and 3; docs/conventions.md, 'Motors') and asks the planner for
the landing trajectory.

Modes (an explicit enum, like rpg's autopilot states; mapped 1:1 onto the MODE_* constants of
birotor_msgs/msg/FlightMode.msg), with the reason of every transition (REASON_*)::

    NOMINAL --fault detected--> FAILURE_DETECTED --one period--> EMERGENCY_LANDING
    with recovery_enabled: FAILURE_DETECTED --one period--> RECOVERY --recovered (or
    recovery_timeout_s)--> EMERGENCY_LANDING
    EMERGENCY_LANDING, RECOVERY or NOMINAL --touchdown--> LANDED --disarm_delay_s--> DISARMED
    any mode --operator--> DISARMED; in flight, no valid odometry for failsafe_disarm_s
    --> DISARMED

Behaviour choices (the node wraps these; the tests pin them down):

* Time-driven and deterministic: :meth:`ModeManager.step` is called once per control period
  with strictly increasing times and returns the status valid from that time for the next
  period. Times are compared with a tolerance of 1e-6 control periods, so ``k * dt`` steps hit
  ``onset + latency`` exactly. At most one mode change per step; odometry failsafes, partial
  losses and second faults are recorded as history entries that keep the mode.
* Faults: a fault is released to the simulator (``faults_to_inject``) on the first step with
  ``t >= onset - control_period_s``, so the simulator holds it before the onset step. It is
  detected on the first step with ``t >= onset + detection_latency_s``. Effectiveness strictly
  below ``failure_effectiveness_threshold`` is a failure: NOMINAL -> FAILURE_DETECTED, which
  lasts exactly one period (the failed motor and its opposite both off from the detection
  on: the opposite rotor's torque is what tumbles the vehicle, the law switching), then
  EMERGENCY_LANDING (``plan_request`` True on that step only). Effectiveness at or above
  the threshold is a partial loss the nominal law tolerates:
  recorded with reason FAULT_DETECTED, no switch. A second failure in the birotor is recorded;
  on the opposite motor it changes nothing (already off); on a motor of the other axis it is
  outside the paper's scope (two motors not on one axis, Sec. II) and the birotor law goes on,
  best effort. Two failures detected on the same step: the earlier onset (then the lower motor
  number) switches the mode, the other is recorded on the same step as a second failure.
* Touchdown, reported by the simulator or seen in the state (height above ground below
  ``touchdown_height_m`` and speed below ``touchdown_speed_mps`` on valid samples spanning
  ``touchdown_dwell_s``), takes EMERGENCY_LANDING or NOMINAL (a normal landing) to LANDED.
  Touchdown before the failure: in NOMINAL it counts only once a valid sample has shown the
  vehicle airborne (above ``touchdown_height_m``), so a vehicle resting on the ground before
  take-off, or an old latched report, does not land and disarm it. Once LANDED, faults not yet
  released are cancelled (a fault on the ground tests nothing) and released faults detected on
  the ground are recorded without a mode switch; run-time injection is refused. A touchdown
  during the one FAILURE_DETECTED period is latched and lands on the step after the law switch
  (the switch and the plan request are not skipped).
* Recovery (``recovery_enabled``): after a late detection the vehicle is tilted and tumbling;
  a landing planned from that state starts metres off. So FAILURE_DETECTED goes to RECOVERY
  (``hold_request`` True on that step: the planner holds the position of the switch at zero
  velocity, the birotor law rights the vehicle and stops the fall), and RECOVERY ends in
  EMERGENCY_LANDING with ``plan_request`` (the landing planned from the state of that step)
  when the odometry has shown, on valid samples spanning ``recovery_dwell_s``, the thrust
  axis within ``recovery_max_tilt_rad`` of the vertical, the tilting body rates (p, q) below
  ``recovery_max_tilt_rate_rad_s`` and the speed below ``recovery_max_speed_mps`` (reason
  RECOVERED), or after ``recovery_timeout_s`` in any case (reason RECOVERY_TIMEOUT: a plan
  from an imperfect state beats no plan).
* Odometry failsafes (the mode stays; the controller holds its last valid command): no new
  sample (time_s newer than the last one) for ``odometry_timeout_periods`` steps ->
  FAILSAFE_STALE_ODOMETRY; a non-finite sample or a jump from the last valid sample larger than
  ``max_position_jump_m`` / ``max_velocity_jump_mps`` per elapsed control period ->
  FAILSAFE_INVALID_ODOMETRY. Invalid samples are not used for touchdown detection (they
  neither advance nor reset the dwell). The first valid sample after a failsafe is logged as a
  recovery (same reason, detail 'recovered: ...'; ``odometry_failsafe`` back to None). Because
  the allowed jump grows with the time since the last valid sample, a real position reset is
  accepted eventually instead of being refused for ever.
* Odometry that never comes back: in flight (NOMINAL, FAILURE_DETECTED, EMERGENCY_LANDING), no
  valid odometry for ``failsafe_disarm_s`` (default 1.0 s; counted from the first step if
  none ever arrived) -> DISARMED with the failsafe's reason. A vehicle that cannot see itself
  cannot land itself: the birotor spins about its z axis at tens of rad/s and its attitude is
  open-loop unstable, so a held command diverges within a fraction of a second into a powered,
  unpredictable crash or fly-away; stopping all motors gives a ballistic fall with the
  propellers stopped, the outcome with the least energy and the most predictable ground point.
  ``failsafe_disarm_s = inf`` disables this (for bench tests only).
* Failure detector (failure_detector.py, optional ``detector`` config): fed with every new
  valid sample that carries attitude and rates, with the command held since the previous
  sample (``rotor_command`` of :meth:`ModeManager.step`, stamped with that sample's time;
  another stamp counts as unknown), in NOMINAL flight above ``detector_min_height_m``
  (elsewhere model (3) of four rotors in the air does not hold: its filters reset). With
  ``faults_annunciated`` (the default, the paper's assumption and PX4's SYS_FAIL_MOT_OFF
  'off') the schedule's faults are announced after ``detection_latency_s`` and the detector
  only monitors; without, nobody announces them ('wrong' in PX4's failure injection) and a
  new failure latch of the detector takes NOMINAL to FAILURE_DETECTED on the step it is
  given (a partial loss is recorded, no switch). ModeStatus.detector carries its status.
* Operator: :meth:`ModeManager.request_disarm` disarms in any mode (a kill switch is not
  refused, only repeated); :meth:`ModeManager.inject` queues a run-time fault that then
  follows the path of a scheduled one.
"""

from collections.abc import Sequence
from dataclasses import dataclass
import enum
import math
from typing import Any

from birotor_control.failure_detector import (
    Decision,
    DetectorStatus,
    FailureDetector,
    FailureDetectorConfig,
)
from birotor_control.odometry_check import odometry_jump
from birotor_msgs_py.samples import OdometrySample
from birotor_node_kit.validation import check_real, is_integer, is_real

N_MOTORS = 4
MOTOR_NONE = 0  # FlightMode.msg MOTOR_NONE


class FlightModeId(enum.IntEnum):
    """Flight mode; names and numbers are those of FlightMode.msg MODE_*."""

    NOMINAL = 0  # four rotors, nominal mission
    FAILURE_DETECTED = 1  # failure detected, switching to the birotor law (one period)
    EMERGENCY_LANDING = 2  # birotor: opposite motor off, tracking the landing trajectory
    LANDED = 3  # touchdown confirmed, motors still commanded by the law
    DISARMED = 4  # all motors at zero
    RECOVERY = 5  # birotor law, holding the switch position until tilt, rates, speed are small

    def __str__(self) -> str:
        return self.name


class TransitionReason(enum.IntEnum):
    """Why the last transition happened; names and numbers are FlightMode.msg REASON_*."""

    STARTUP = 0
    FAULT_DETECTED = 1
    LAW_SWITCHED = 2
    TOUCHDOWN = 3
    DISARM_AFTER_LANDING = 4
    FAILSAFE_STALE_ODOMETRY = 5
    FAILSAFE_INVALID_ODOMETRY = 6
    OPERATOR = 7
    RECOVERED = 8
    RECOVERY_TIMEOUT = 9

    def __str__(self) -> str:
        return self.name


def flight_mode_to_string(mode: int) -> str:
    """Return the name of a flight mode ('EMERGENCY_LANDING'), or 'UNKNOWN(<n>)'."""
    try:
        return FlightModeId(mode).name
    except ValueError:
        return f'UNKNOWN({mode!r})'


def transition_reason_to_string(reason: int) -> str:
    """Return the name of a transition reason ('TOUCHDOWN'), or 'UNKNOWN(<n>)'."""
    try:
        return TransitionReason(reason).name
    except ValueError:
        return f'UNKNOWN({reason!r})'


def opposite_motor(motor: int) -> int:
    """Motor on the same axis as motor (1..4): pairs 1-3 and 2-4 (docs/conventions.md)."""
    if not is_integer(motor) or not 1 <= motor <= N_MOTORS:
        raise ValueError(f'motor must be an integer in [1, {N_MOTORS}], got {motor!r}')
    return (int(motor) + 1) % N_MOTORS + 1


# --- validation helpers: a bad value is refused with the field name and the valid range -------

def _check_motor(name: str, value: Any) -> int:
    if not is_integer(value) or not 1 <= value <= N_MOTORS:
        raise ValueError(f'{name} must be an integer in [1, {N_MOTORS}], got {value!r}')
    return int(value)


@dataclass(frozen=True)
class ScheduledFault:
    """
    A motor fault: from onset_time_s on, the motor gives effectiveness times its thrust/drag.

    motor: 1..4 (paper numbering); effectiveness: 0..1 (0 = propeller lost);
    onset_time_s: >= 0, s (sim time). Same fields as birotor_msgs/msg/MotorFault.msg.
    """

    motor: int
    effectiveness: float
    onset_time_s: float

    def __post_init__(self) -> None:
        object.__setattr__(self, 'motor', _check_motor('motor', self.motor))
        object.__setattr__(self, 'effectiveness', check_real(
            'effectiveness', self.effectiveness, 'a number in [0, 1]', lambda x: 0.0 <= x <= 1.0))
        object.__setattr__(self, 'onset_time_s', check_real(
            'onset_time_s', self.onset_time_s, 'a finite number >= 0 s', lambda x: x >= 0.0))


def scheduled_faults_from_lists(motors: Sequence[int], effectiveness: Sequence[float],
                                onset_time_s: Sequence[float]) -> tuple[ScheduledFault, ...]:
    """
    Build scheduled faults from three parallel lists (the shape of ROS array parameters).

    ValueError names the list and index of a bad entry, or the lists whose lengths differ.
    """
    if not len(motors) == len(effectiveness) == len(onset_time_s):
        raise ValueError('fault_motors, fault_effectiveness and fault_onset_time_s must have '
                         f'the same length, got {len(motors)}, {len(effectiveness)}, '
                         f'{len(onset_time_s)}')
    faults = []
    for i, (m, e, t) in enumerate(zip(motors, effectiveness, onset_time_s, strict=True)):
        try:
            faults.append(ScheduledFault(m, e, t))
        except ValueError as error:
            raise ValueError(f'scheduled fault [{i}]: {error}') from None
    return tuple(faults)


@dataclass(frozen=True)
class ModeManagerConfig:
    """
    Configuration of the mode manager (SI units; validated, ValueError names field and range).

    Heights are along z of odom (up); ``velocity`` jumps are per control period.
    """

    control_period_s: float = 0.01  # > 0, s: period of step()
    detection_latency_s: float = 0.01  # >= 0, s: onset -> FAILURE_DETECTED (one period)
    failure_effectiveness_threshold: float = 0.5  # (0, 1]: below = failure, else partial loss
    scheduled_faults: tuple[ScheduledFault, ...] = ()
    start_mode: FlightModeId = FlightModeId.NOMINAL  # NOMINAL or EMERGENCY_LANDING (paper)
    initial_failed_motor: int = MOTOR_NONE  # 1..4 with EMERGENCY_LANDING, else 0
    touchdown_height_m: float = 0.05  # > 0, m above ground_height_m
    touchdown_speed_mps: float = 0.1  # > 0, m/s
    touchdown_dwell_s: float = 0.2  # >= 0, s both hold before touchdown is declared
    ground_height_m: float = 0.0  # m, z of the ground in odom
    disarm_delay_s: float = 1.0  # >= 0, s: LANDED -> DISARMED
    odometry_timeout_periods: int = 5  # >= 1 periods without a new sample -> stale
    max_position_jump_m: float = 0.5  # > 0, m per control period
    max_velocity_jump_mps: float = 2.0  # > 0, m/s per control period
    failsafe_disarm_s: float = 1.0  # > 0 (inf: never), s without valid odometry in flight
    recovery_enabled: bool = False  # FAILURE_DETECTED -> RECOVERY -> EMERGENCY_LANDING
    recovery_max_tilt_rad: float = 0.26  # > 0, rad: thrust axis from the vertical (15 deg)
    recovery_max_tilt_rate_rad_s: float = 1.5  # > 0, rad/s: |(p, q)|, body (not the spin)
    recovery_max_speed_mps: float = 1.0  # > 0, m/s (the landing plans from a moving state)
    recovery_dwell_s: float = 0.1  # >= 0, s all three hold before RECOVERED
    recovery_timeout_s: float = 3.0  # > 0, s in RECOVERY -> EMERGENCY_LANDING anyway
    # Faults announced to the flight software after detection_latency_s (PX4 SYS_FAIL_MOT_OFF
    # 'off'); False: released to the simulator only, the detector must find them ('wrong').
    faults_annunciated: bool = True
    detector: FailureDetectorConfig | None = None  # None: no detector
    detector_min_height_m: float = 0.1  # >= 0, m above ground_height_m: below, no detection

    def __post_init__(self) -> None:
        self._check_detector_fields()
        pos, nonneg = 'a finite number > 0', 'a finite number >= 0'
        checks = (
            ('control_period_s', pos + ' s', lambda x: x > 0.0),
            ('detection_latency_s', nonneg + ' s', lambda x: x >= 0.0),
            ('failure_effectiveness_threshold', 'a number in (0, 1]', lambda x: 0.0 < x <= 1.0),
            ('touchdown_height_m', pos + ' m', lambda x: x > 0.0),
            ('touchdown_speed_mps', pos + ' m/s', lambda x: x > 0.0),
            ('touchdown_dwell_s', nonneg + ' s', lambda x: x >= 0.0),
            ('ground_height_m', 'a finite number (m)', lambda x: True),
            ('disarm_delay_s', nonneg + ' s', lambda x: x >= 0.0),
            ('max_position_jump_m', pos + ' m', lambda x: x > 0.0),
            ('max_velocity_jump_mps', pos + ' m/s', lambda x: x > 0.0),
            ('recovery_max_tilt_rad', 'a number in (0, pi] rad', lambda x: 0.0 < x <= math.pi),
            ('recovery_max_tilt_rate_rad_s', pos + ' rad/s', lambda x: x > 0.0),
            ('recovery_max_speed_mps', pos + ' m/s', lambda x: x > 0.0),
            ('recovery_dwell_s', nonneg + ' s', lambda x: x >= 0.0),
            ('recovery_timeout_s', pos + ' s', lambda x: x > 0.0),
        )
        for name, valid, ok in checks:
            object.__setattr__(self, name, check_real(name, getattr(self, name), valid, ok))
        object.__setattr__(self, 'failsafe_disarm_s', check_real(
            'failsafe_disarm_s', self.failsafe_disarm_s, 'a number > 0 s (inf: never)',
            lambda x: x > 0.0, allow_inf=True))
        periods = self.odometry_timeout_periods
        if not is_integer(periods) or periods < 1:
            raise ValueError(f'odometry_timeout_periods must be an integer >= 1, got {periods!r}')
        object.__setattr__(self, 'odometry_timeout_periods', int(periods))
        if not isinstance(self.recovery_enabled, bool):
            raise ValueError(f'recovery_enabled must be a bool, got {self.recovery_enabled!r}')

        faults = self.scheduled_faults
        if isinstance(faults, (str, bytes)) or not isinstance(faults, Sequence):
            raise ValueError(f'scheduled_faults must be a sequence of ScheduledFault, '
                             f'got {faults!r}')
        for i, fault in enumerate(faults):
            if not isinstance(fault, ScheduledFault):
                raise ValueError(f'scheduled_faults[{i}] must be a ScheduledFault, got {fault!r}')
        object.__setattr__(self, 'scheduled_faults', tuple(faults))

        allowed = (FlightModeId.NOMINAL, FlightModeId.EMERGENCY_LANDING)
        if isinstance(self.start_mode, str) and self.start_mode in ('NOMINAL',
                                                                    'EMERGENCY_LANDING'):
            object.__setattr__(self, 'start_mode', FlightModeId[self.start_mode])
        if not is_integer(self.start_mode) or self.start_mode not in [int(m) for m in allowed]:
            raise ValueError('start_mode must be NOMINAL (0) or EMERGENCY_LANDING (2), by number '
                             'or name, '
                             f'got {self.start_mode!r}')
        object.__setattr__(self, 'start_mode', FlightModeId(self.start_mode))
        motor = self.initial_failed_motor
        if self.start_mode == FlightModeId.EMERGENCY_LANDING:
            object.__setattr__(self, 'initial_failed_motor', _check_motor(
                'initial_failed_motor (required with start_mode EMERGENCY_LANDING)', motor))
        elif not is_integer(motor) or motor != MOTOR_NONE:
            raise ValueError('initial_failed_motor must be 0 (none) with start_mode NOMINAL, '
                             f'got {motor!r}')


    def _check_detector_fields(self) -> None:
        if not isinstance(self.faults_annunciated, bool):
            raise ValueError(f'faults_annunciated must be a bool, got {self.faults_annunciated!r}')
        if self.detector is not None and not isinstance(self.detector, FailureDetectorConfig):
            raise ValueError(f'detector must be a FailureDetectorConfig or None, got '
                             f'{self.detector!r}')
        if not self.faults_annunciated and self.detector is None:
            raise ValueError('faults_annunciated False needs a detector: nobody would find the '
                             'fault')
        object.__setattr__(self, 'detector_min_height_m', check_real(
            'detector_min_height_m', self.detector_min_height_m, 'a finite number >= 0 m',
            lambda x: x >= 0.0))


@dataclass(frozen=True)
class RotorCommandSample:
    """
    The rotor speeds the controller commanded for the step stamped time_s (rad/s, motor
    1..4), held until the next step: birotor_msgs/ControllerState rotor_speed_command.
    """

    time_s: float
    rotor_speeds_rad_s: tuple[float, float, float, float]


@dataclass(frozen=True)
class ModeTransition:
    """
    One history entry: a mode change, or an event recorded without changing the mode.

    from_mode is None for the startup entry; from_mode == to_mode for odometry failsafes,
    recoveries, partial losses and second faults.
    """

    time_s: float
    from_mode: FlightModeId | None
    to_mode: FlightModeId
    reason: TransitionReason
    detail: str

    @property
    def mode_changed(self) -> bool:
        """True if the entry changed the mode (the startup entry counts as a change)."""
        return self.from_mode != self.to_mode


@dataclass(frozen=True)
class ModeStatus:
    """
    Status valid from time_s for the next control period (the content of FlightMode.msg).

    motors_off[i] is motor i + 1. reason/detail/transition_time_s are those of the last
    history entry. The node acts on: faults_to_inject (publish each on fault/injected now,
    ahead of its onset), plan_request (True once, when EMERGENCY_LANDING starts: plan the
    landing from the current state), hold_request (True once, when RECOVERY starts: hold the
    position of the current state at zero velocity). new_transitions: history entries since
    the last step.
    """

    time_s: float
    mode: FlightModeId
    failed_motor: int
    motors_off: tuple[bool, bool, bool, bool]
    reason: TransitionReason
    detail: str
    transition_time_s: float
    faults_to_inject: tuple[ScheduledFault, ...] = ()
    plan_request: bool = False
    odometry_failsafe: TransitionReason | None = None
    new_transitions: tuple[ModeTransition, ...] = ()
    hold_request: bool = False
    detector: DetectorStatus | None = None  # the failure detector after this step (or None)

    @property
    def fault_to_inject(self) -> ScheduledFault | None:
        """The first fault released on this step, or None (normally at most one is)."""
        return self.faults_to_inject[0] if self.faults_to_inject else None


_IN_FLIGHT = (FlightModeId.NOMINAL, FlightModeId.FAILURE_DETECTED,
              FlightModeId.EMERGENCY_LANDING, FlightModeId.RECOVERY)


class ModeManager:
    """
    The fault injector / mode state machine (see the module docstring for the behaviour).

    Call :meth:`step` once per control period; :meth:`inject` and :meth:`request_disarm`
    between steps (from a service callback).
    """

    def __init__(self, config: ModeManagerConfig | None = None) -> None:
        self._config = config if config is not None else ModeManagerConfig()
        cfg = self._config
        self._eps_s = 1e-6 * cfg.control_period_s
        self._mode = cfg.start_mode
        self._failed_motor = cfg.initial_failed_motor
        self._birotor = cfg.start_mode == FlightModeId.EMERGENCY_LANDING
        self._history: list[ModeTransition] = []
        self._reported = 0  # history entries already returned in a status
        self._started = False
        self._last_step_s: float | None = None
        self._first_step_s: float | None = None
        self._mode_since_s = math.nan
        self._plan_pending = self._birotor  # the paper case plans on its first step
        # faults: queued -> released (published) -> detected
        self._queued: list[ScheduledFault] = sorted(cfg.scheduled_faults,
                                                    key=lambda f: f.onset_time_s)
        self._released: list[ScheduledFault] = []
        self._cancelled: list[ScheduledFault] = []
        # odometry
        self._last_sample_time_s: float | None = None  # newest sample seen (valid or not)
        self._last_seen: OdometrySample | None = None  # the object passed last time
        self._last_valid: OdometrySample | None = None
        self._last_valid_step_s: float | None = None
        self._missing_periods = 0
        self._failsafe: TransitionReason | None = None
        self._failsafe_since_s = math.nan
        # touchdown
        self._airborne = False
        self._dwell_start_s: float | None = None
        self._touchdown_pending: str | None = None
        # recovery: start of the run of valid samples that show the vehicle recovered
        self._recovered_since_s: float | None = None
        # failure detector (failure_detector.py): fed with every new valid sample
        self._detector = FailureDetector(cfg.detector) if cfg.detector is not None else None
        self._detector_status: DetectorStatus | None = None
        self._detector_sample_s: float | None = None  # time of the last sample it was given
        self._status = ModeStatus(
            time_s=math.nan, mode=self._mode, failed_motor=self._failed_motor,
            motors_off=self._motors_off(), reason=TransitionReason.STARTUP,
            detail='not started: step() not called yet', transition_time_s=math.nan)

    # --- read-only views ------------------------------------------------------------------

    @property
    def config(self) -> ModeManagerConfig:
        """The configuration."""
        return self._config

    @property
    def mode(self) -> FlightModeId:
        """The current mode."""
        return self._mode

    @property
    def status(self) -> ModeStatus:
        """The last status (also updated by request_disarm)."""
        return self._status

    @property
    def history(self) -> tuple[ModeTransition, ...]:
        """Every transition and recorded event, oldest first."""
        return tuple(self._history)

    @property
    def pending_faults(self) -> tuple[ScheduledFault, ...]:
        """Faults not yet released to the simulator, by onset."""
        return tuple(self._queued)

    @property
    def cancelled_faults(self) -> tuple[ScheduledFault, ...]:
        """Faults dropped unreleased because the vehicle landed or was disarmed."""
        return tuple(self._cancelled)

    # --- run-time requests ----------------------------------------------------------------

    def inject(self, motor: Any, effectiveness: Any, t_s: Any,
               delay_s: Any = 0.0) -> tuple[bool, str]:
        """
        Queue a run-time fault with onset t_s + delay_s (s); return (accepted, message).

        Refused, with the reason, for a motor outside 1..4, an effectiveness outside [0, 1],
        a non-finite time, a negative or non-finite delay, and in LANDED or DISARMED. An
        accepted fault follows the path of a scheduled one (release one period ahead of the
        onset, detection after the latency).
        """
        if not is_integer(motor) or not 1 <= motor <= N_MOTORS:
            return False, f'refused: motor must be an integer in [1, {N_MOTORS}], got {motor!r}'
        if not is_real(effectiveness) or not math.isfinite(effectiveness) or not (
                0.0 <= effectiveness <= 1.0):
            return False, ('refused: effectiveness must be a finite number in [0, 1], '
                           f'got {effectiveness!r}')
        if not is_real(t_s) or not math.isfinite(t_s):
            return False, f'refused: t_s must be a finite time in s, got {t_s!r}'
        if not is_real(delay_s) or not math.isfinite(delay_s) or delay_s < 0.0:
            return False, f'refused: delay_s must be a finite number >= 0 s, got {delay_s!r}'
        if self._mode == FlightModeId.DISARMED:
            return False, 'refused: vehicle is DISARMED, all motors are already off'
        if self._mode == FlightModeId.LANDED:
            return False, ('refused: vehicle has LANDED; a fault on the ground tests nothing '
                           'and would not switch the mode')
        onset_s = float(t_s) + float(delay_s)
        fault = ScheduledFault(int(motor), float(effectiveness), max(onset_s, 0.0))
        self._queued.append(fault)
        self._queued.sort(key=lambda f: f.onset_time_s)
        kind = ('failure (below threshold '
                f'{self._config.failure_effectiveness_threshold:.2f}: birotor switch)'
                if self._is_failure(fault) else
                'partial loss (tolerated by the nominal law: recorded, no switch)')
        release_s = fault.onset_time_s - self._config.control_period_s
        return True, (f'accepted: motor {fault.motor} to effectiveness '
                      f'{fault.effectiveness:.2f} at {fault.onset_time_s:.3f} s, a {kind}; '
                      f'released to the simulator at the first step >= {release_s:.3f} s')

    def request_disarm(self, t_s: Any) -> tuple[bool, str]:
        """
        Operator disarm (kill switch) at t_s: DISARMED with reason OPERATOR, in any mode.

        Only a repeated request (already DISARMED) or a non-finite time is refused.
        """
        if not is_real(t_s) or not math.isfinite(t_s):
            return False, f'refused: t_s must be a finite time in s, got {t_s!r}'
        if self._mode == FlightModeId.DISARMED:
            return False, 'refused: already DISARMED'
        t = float(t_s)
        self._ensure_started(t)
        previous = self._mode
        self._change(t, FlightModeId.DISARMED, TransitionReason.OPERATOR,
                     f'operator request in {previous.name}: all motors off')
        self._status = self._make_status(t, (), False, new=(), reported=False)
        return True, f'accepted: DISARMED from {previous.name}'

    # --- the state machine ----------------------------------------------------------------

    def step(self, t_s: float, odometry: OdometrySample | None,
             touchdown_reported: bool = False,
             rotor_command: RotorCommandSample | None = None) -> ModeStatus:
        """
        Advance to time t_s (s, strictly increasing) with the latest odometry and touchdown.

        odometry: the latest sample (the same sample again counts as no new sample), or None.
        touchdown_reported: the simulator reported ground contact since the last step.
        rotor_command: the command of the step of the previous sample (the speeds held from
        it to this sample), for the failure detector; None: unknown.
        Return the status valid from t_s for the next control period.
        """
        if not is_real(t_s) or not math.isfinite(t_s):
            raise ValueError(f't_s must be a finite time in s, got {t_s!r}')
        t = float(t_s)
        if self._last_step_s is not None and t <= self._last_step_s:
            raise ValueError(f't_s must increase from step to step: {t} after '
                             f'{self._last_step_s}')
        if self._first_step_s is None:
            self._first_step_s = t
        self._last_step_s = t
        self._ensure_started(t)

        new_sample = self._process_odometry(t, odometry)
        if new_sample:
            self._run_detector(odometry, rotor_command)
        if touchdown_reported:
            self._latch_touchdown('touchdown reported by the simulator')
        released = self._release_faults(t)

        cfg = self._config
        plan_request = hold_request = False
        if self._mode in _IN_FLIGHT and self._failsafe is not None and self._valid_age_s(
                t) >= cfg.failsafe_disarm_s - self._eps_s:
            self._change(t, FlightModeId.DISARMED, self._failsafe,
                         f'no valid odometry for {self._valid_age_s(t):.3f} s in flight '
                         f'({self._failsafe.name}, limit {cfg.failsafe_disarm_s:.3f} s): a '
                         'vehicle that cannot see itself cannot land itself; all motors off')
        elif self._mode == FlightModeId.FAILURE_DETECTED:
            m = self._failed_motor
            self._birotor = True
            off = (f'birotor law active: motors {min(m, opposite_motor(m))} and '
                   f'{max(m, opposite_motor(m))} off (failed motor {m} and its opposite '
                   f'{opposite_motor(m)}); ')
            if cfg.recovery_enabled:
                self._start_recovery(t, off)
                hold_request = True
            else:
                self._change(t, FlightModeId.EMERGENCY_LANDING, TransitionReason.LAW_SWITCHED,
                             off + 'landing plan requested from the current state')
                self._plan_pending = True
        elif self._touchdown_pending is not None and self._mode in (
                FlightModeId.NOMINAL, FlightModeId.EMERGENCY_LANDING, FlightModeId.RECOVERY):
            detail = self._touchdown_pending
            cancelled = self._cancel_queued()
            if cancelled:
                detail += f'; {cancelled} not yet released, cancelled'
            self._change(t, FlightModeId.LANDED, TransitionReason.TOUCHDOWN, detail)
        elif self._mode == FlightModeId.LANDED and t >= (
                self._mode_since_s + cfg.disarm_delay_s - self._eps_s):
            self._change(t, FlightModeId.DISARMED, TransitionReason.DISARM_AFTER_LANDING,
                         f'landed for {t - self._mode_since_s:.3f} s (disarm delay '
                         f'{cfg.disarm_delay_s:.3f} s): all motors off')
        elif self._mode == FlightModeId.RECOVERY:
            self._end_recovery_if_done(t)
        if self._mode == FlightModeId.EMERGENCY_LANDING and self._plan_pending:
            plan_request = True
            self._plan_pending = False
        self._detect_faults(t)
        self._apply_detector_decision(t)

        new = tuple(self._history[self._reported:])
        self._status = self._make_status(t, released, plan_request, new,
                                         hold_request=hold_request)
        return self._status

    # --- recovery (module docstring, 'Recovery') -------------------------------------------

    def _start_recovery(self, t: float, detail: str) -> None:
        cfg = self._config
        self._recovered_since_s = None
        self._change(t, FlightModeId.RECOVERY, TransitionReason.LAW_SWITCHED,
                     detail + 'RECOVERY: holding the position of this step at zero velocity '
                     f'until tilt < {math.degrees(cfg.recovery_max_tilt_rad):.1f} deg, tilt '
                     f'rate < {cfg.recovery_max_tilt_rate_rad_s:.2f} rad/s, speed < '
                     f'{cfg.recovery_max_speed_mps:.2f} m/s for {cfg.recovery_dwell_s:.3f} s '
                     f'(at most {cfg.recovery_timeout_s:.2f} s)')

    def _end_recovery_if_done(self, t: float) -> None:
        """RECOVERY -> EMERGENCY_LANDING (plan requested) when recovered or timed out."""
        cfg = self._config
        in_recovery = t - self._mode_since_s
        since = self._recovered_since_s
        sample = self._last_valid
        if since is not None and sample is not None and (
                sample.time_s - since >= cfg.recovery_dwell_s - self._eps_s):
            self._change(t, FlightModeId.EMERGENCY_LANDING, TransitionReason.RECOVERED,
                         f'recovered after {in_recovery:.3f} s: {recovery_summary(sample)} '
                         f'for {sample.time_s - since:.3f} s; landing plan requested from '
                         'the current state')
        elif in_recovery >= cfg.recovery_timeout_s - self._eps_s:
            state = recovery_summary(sample) if sample is not None else 'no valid odometry'
            self._change(t, FlightModeId.EMERGENCY_LANDING, TransitionReason.RECOVERY_TIMEOUT,
                         f'not recovered within {cfg.recovery_timeout_s:.3f} s ({state}); '
                         'landing plan requested from the current state anyway')
        else:
            return
        self._plan_pending = True

    def _update_recovery_from_state(self, sample: OdometrySample) -> None:
        """Start or reset the run of recovered samples (called on every valid sample)."""
        if self._mode != FlightModeId.RECOVERY:
            self._recovered_since_s = None
            return
        if is_recovered(sample, self._config):
            if self._recovered_since_s is None:
                self._recovered_since_s = sample.time_s
        else:
            self._recovered_since_s = None

    # --- internals ------------------------------------------------------------------------

    def _ensure_started(self, t: float) -> None:
        if self._started:
            return
        self._started = True
        self._mode_since_s = t
        if self._birotor:
            m = self._failed_motor
            detail = (f'start in EMERGENCY_LANDING with motor {m} failed (case '
                      f'studies A-C of the paper): motors {min(m, opposite_motor(m))} and '
                      f'{max(m, opposite_motor(m))} off; landing plan requested')
        else:
            detail = 'start in NOMINAL: four rotors'
        self._history.append(ModeTransition(t, None, self._mode, TransitionReason.STARTUP,
                                            detail))

    def _change(self, t: float, mode: FlightModeId, reason: TransitionReason,
                detail: str) -> None:
        self._history.append(ModeTransition(t, self._mode, mode, reason, detail))
        if mode != self._mode:
            self._mode = mode
            self._mode_since_s = t
            if mode == FlightModeId.DISARMED:
                self._cancel_queued()
                self._released.clear()
                self._plan_pending = False

    def _record(self, t: float, reason: TransitionReason, detail: str) -> None:
        self._change(t, self._mode, reason, detail)

    def _make_status(self, t: float, released: tuple[ScheduledFault, ...], plan_request: bool,
                     new: tuple[ModeTransition, ...], reported: bool = True,
                     hold_request: bool = False) -> ModeStatus:
        if reported:
            self._reported = len(self._history)
        last = self._history[-1]
        return ModeStatus(
            time_s=t, mode=self._mode, failed_motor=self._failed_motor,
            motors_off=self._motors_off(), reason=last.reason, detail=last.detail,
            transition_time_s=last.time_s, faults_to_inject=released, plan_request=plan_request,
            odometry_failsafe=self._failsafe, new_transitions=new, hold_request=hold_request,
            detector=self._detector_status)

    def _motors_off(self) -> tuple[bool, bool, bool, bool]:
        if self._mode == FlightModeId.DISARMED:
            return (True,) * N_MOTORS
        off = [False] * N_MOTORS
        if self._failed_motor != MOTOR_NONE:
            off[self._failed_motor - 1] = True
            if self._birotor or self._mode == FlightModeId.FAILURE_DETECTED:
                off[opposite_motor(self._failed_motor) - 1] = True
        return tuple(off)

    def _is_failure(self, fault: ScheduledFault) -> bool:
        return fault.effectiveness < self._config.failure_effectiveness_threshold

    def _cancel_queued(self) -> str:
        if not self._queued:
            return ''
        text = ', '.join(f'motor {f.motor} at {f.onset_time_s:.3f} s' for f in self._queued)
        count = len(self._queued)
        self._cancelled.extend(self._queued)
        self._queued.clear()
        return f'{count} fault(s) ({text})'

    def _release_faults(self, t: float) -> tuple[ScheduledFault, ...]:
        if self._mode in (FlightModeId.LANDED, FlightModeId.DISARMED):
            return ()
        due = [f for f in self._queued
               if t >= f.onset_time_s - self._config.control_period_s - self._eps_s]
        for fault in due:
            self._queued.remove(fault)
            self._released.append(fault)
        return tuple(due)

    def _detect_faults(self, t: float) -> None:
        cfg = self._config
        if not cfg.faults_annunciated:
            return  # nobody tells the flight software: only the detector can find it
        due = sorted((f for f in self._released
                      if t >= f.onset_time_s + cfg.detection_latency_s - self._eps_s),
                     key=lambda f: (f.onset_time_s, f.motor))
        for fault in due:
            self._released.remove(fault)
            m, eff = fault.motor, fault.effectiveness
            what = (f'motor {m} effectiveness {eff:.2f} (onset {fault.onset_time_s:.3f} s, '
                    f'detection latency {cfg.detection_latency_s:.3f} s)')
            threshold = cfg.failure_effectiveness_threshold
            if not self._is_failure(fault):
                self._record(t, TransitionReason.FAULT_DETECTED,
                             f'partial loss: {what} >= threshold {threshold:.2f}; recorded, '
                             f'the {"birotor" if self._birotor else "nominal"} law goes on')
            elif self._mode == FlightModeId.NOMINAL:
                self._failed_motor = m
                self._change(t, FlightModeId.FAILURE_DETECTED, TransitionReason.FAULT_DETECTED,
                             f'failure: {what} < threshold {threshold:.2f}; motor {m} off, '
                             f'switching to the birotor law (opposite motor {opposite_motor(m)})')
            elif self._mode in (FlightModeId.LANDED, FlightModeId.DISARMED):
                if self._failed_motor == MOTOR_NONE:
                    self._failed_motor = m
                self._record(t, TransitionReason.FAULT_DETECTED,
                             f'failure on the ground: {what}; recorded, no mode switch')
            elif m in (self._failed_motor, opposite_motor(self._failed_motor)):
                self._record(t, TransitionReason.FAULT_DETECTED,
                             f'second failure: {what}; motor {m} is off in the birotor '
                             f'(pair {min(m, opposite_motor(m))}-{max(m, opposite_motor(m))}), '
                             'nothing changes')
            else:
                self._record(t, TransitionReason.FAULT_DETECTED,
                             f'second failure: {what} on the other axis than motor '
                             f'{self._failed_motor}: outside the scope of the paper '
                             '(two motors not on one axis); the birotor law goes on, best effort')

    def _valid_age_s(self, t: float) -> float:
        ref = self._last_valid_step_s if self._last_valid_step_s is not None else (
            self._first_step_s)
        return t - ref

    def _process_odometry(self, t: float, odometry: OdometrySample | None) -> bool:
        """Monitor the odometry; True when odometry is a new valid sample."""
        cfg = self._config
        is_new = odometry is not None and odometry is not self._last_seen and (
            self._last_sample_time_s is None or odometry.time_s > self._last_sample_time_s)
        if odometry is not None:
            self._last_seen = odometry
        monitor = self._mode != FlightModeId.DISARMED
        if not is_new:
            self._missing_periods += 1
            if (monitor and self._missing_periods >= cfg.odometry_timeout_periods
                    and self._failsafe != TransitionReason.FAILSAFE_STALE_ODOMETRY):
                since = ('no odometry received yet' if self._last_sample_time_s is None else
                         f'last sample at {self._last_sample_time_s:.3f} s')
                self._enter_failsafe(t, TransitionReason.FAILSAFE_STALE_ODOMETRY,
                                     f'odometry stale: no new sample for '
                                     f'{self._missing_periods} periods ({since})')
            return False
        self._missing_periods = 0
        self._last_sample_time_s = odometry.time_s
        problem = self._invalidity(odometry)
        if problem is not None:
            if monitor and self._failsafe != TransitionReason.FAILSAFE_INVALID_ODOMETRY:
                self._enter_failsafe(t, TransitionReason.FAILSAFE_INVALID_ODOMETRY,
                                     f'odometry invalid: {problem}; sample ignored')
            return False
        if self._failsafe is not None:
            gap = t - self._failsafe_since_s
            self._record(t, self._failsafe,
                         f'recovered: valid odometry again after {gap:.3f} s of '
                         f'{self._failsafe.name}; holding mode {self._mode.name}')
            self._failsafe = None
        self._last_valid = odometry
        self._last_valid_step_s = t
        self._update_touchdown_from_state(odometry)
        self._update_recovery_from_state(odometry)
        return True

    def _enter_failsafe(self, t: float, reason: TransitionReason, detail: str) -> None:
        if self._failsafe is None:
            self._failsafe_since_s = t
        self._failsafe = reason
        self._record(t, reason, f'{detail}; mode {self._mode.name} kept, controller holds its '
                                'last valid command')

    def _invalidity(self, sample: OdometrySample) -> str | None:
        if not sample.is_finite():
            position = ', '.join(f'{v:.3f}' for v in sample.position_m)
            velocity = ', '.join(f'{v:.3f}' for v in sample.velocity_mps)
            return (f'non-finite values (t {sample.time_s:.3f} s, position ({position}) m, '
                    f'velocity ({velocity}) m/s)')
        last = self._last_valid
        if last is None:
            return None
        cfg = self._config
        return odometry_jump((sample.time_s - last.time_s) / cfg.control_period_s,
                             sample.position_m, last.position_m, cfg.max_position_jump_m,
                             sample.velocity_mps, last.velocity_mps, cfg.max_velocity_jump_mps)

    def _latch_touchdown(self, detail: str) -> None:
        if self._touchdown_pending is not None:
            return
        if self._mode in (FlightModeId.FAILURE_DETECTED, FlightModeId.EMERGENCY_LANDING,
                          FlightModeId.RECOVERY) or (
                self._mode == FlightModeId.NOMINAL and self._airborne):
            self._touchdown_pending = detail

    def _update_touchdown_from_state(self, sample: OdometrySample) -> None:
        cfg = self._config
        height = sample.position_m[2] - cfg.ground_height_m
        speed = sample.speed_mps()
        if height >= cfg.touchdown_height_m:
            self._airborne = True
        if height < cfg.touchdown_height_m and speed < cfg.touchdown_speed_mps:
            if self._dwell_start_s is None:
                self._dwell_start_s = sample.time_s
            dwell = sample.time_s - self._dwell_start_s
            if dwell >= cfg.touchdown_dwell_s - self._eps_s:
                self._latch_touchdown(
                    f'touchdown seen in the state: height {height:.3f} m < '
                    f'{cfg.touchdown_height_m:.3f} m and speed {speed:.3f} m/s < '
                    f'{cfg.touchdown_speed_mps:.3f} m/s for {dwell:.3f} s (dwell '
                    f'{cfg.touchdown_dwell_s:.3f} s)')
        else:
            self._dwell_start_s = None

    # --- the failure detector (failure_detector.py) ----------------------------------------

    def _run_detector(self, sample: OdometrySample, command: RotorCommandSample | None) -> None:
        """Feed the detector one new valid sample (decided on the sample's own time).

        It runs in NOMINAL flight above detector_min_height_m (model (3) of four rotors in
        the air); elsewhere its filters reset. The command must be the one of the previous
        sample's step (held until this sample), else the period is unknown to it (reset).
        """
        if self._detector is None:
            return
        cfg = self._config
        active = (self._mode == FlightModeId.NOMINAL
                  and sample.position_m[2] - cfg.ground_height_m >= cfg.detector_min_height_m)
        speeds = None
        previous = self._detector_sample_s
        if command is not None and previous is not None and abs(
                command.time_s - previous) <= self._eps_s:
            speeds = command.rotor_speeds_rad_s
        self._detector_sample_s = sample.time_s
        self._detector_status = self._detector.update(
            sample.time_s, sample.orientation_wxyz, sample.angular_velocity_rad_s,
            sample.velocity_mps, speeds, active=active)

    def _apply_detector_decision(self, t: float) -> None:
        """A new latch of the detector switches the mode when faults are not announced.

        Announced faults (the paper's assumption): the detector only monitors; its status
        is published, the oracle switches. Not announced: a failure takes NOMINAL to
        FAILURE_DETECTED as the oracle would; a partial loss is recorded, no switch.
        """
        status = self._detector_status
        if status is None or not status.new_decision or self._config.faults_annunciated:
            return
        m = status.motor
        what = (f'motor {m} effectiveness ~{status.effectiveness:.2f} ({status.cause.name}, '
                f'decided on odometry t = {status.decision_time_s:.3f} s)')
        if status.decision == Decision.FAILURE and self._mode == FlightModeId.NOMINAL:
            self._failed_motor = m
            self._change(t, FlightModeId.FAILURE_DETECTED, TransitionReason.FAULT_DETECTED,
                         f'failure detected by the residual detector: {what}; motor {m} off, '
                         f'switching to the birotor law (opposite motor {opposite_motor(m)})')
        else:
            self._record(t, TransitionReason.FAULT_DETECTED,
                         f'{status.decision.name.lower().replace("_", " ")} detected by the '
                         f'residual detector: {what}; recorded, no switch')


def tilt_and_rates(sample: OdometrySample) -> tuple[float, float]:
    """(tilt of the thrust axis from the vertical [rad], |(p, q)| [rad/s]) of a valid sample.

    The tilt is acos(R33) of base_link in odom, R33 = 1 - 2 (x^2 + y^2) for a unit quaternion
    (the body z axis's vertical component); (p, q) are the tilting body rates (FLU), not the
    birotor's spin r.
    """
    w, x, y, z = sample.orientation_wxyz
    r33 = 1.0 - 2.0 * (x * x + y * y) / (w * w + x * x + y * y + z * z)
    p, q, _ = sample.angular_velocity_rad_s
    return math.acos(max(-1.0, min(1.0, r33))), math.hypot(p, q)


def is_recovered(sample: OdometrySample, config: ModeManagerConfig) -> bool:
    """True if the sample shows the vehicle recovered (tilt, tilt rate, speed all small)."""
    tilt, rates = tilt_and_rates(sample)
    return (sample.speed_mps() < config.recovery_max_speed_mps
            and tilt < config.recovery_max_tilt_rad
            and rates < config.recovery_max_tilt_rate_rad_s)


def recovery_summary(sample: OdometrySample) -> str:
    """'tilt 3.1 deg, tilt rate 0.40 rad/s, speed 0.12 m/s'."""
    tilt, rates = tilt_and_rates(sample)
    return (f'tilt {math.degrees(tilt):.1f} deg, tilt rate {rates:.2f} rad/s, speed '
            f'{sample.speed_mps():.2f} m/s')
