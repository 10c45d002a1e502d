"""
Propeller-loss detector: which motor lost how much of its thrust, from what the flight
software measures (no ROS imports).

Inputs, once per control period: the odometry (attitude, body rates, velocity) and the rotor
speeds the controller commanded over the period that ends at that sample. Never the
simulator's fault state. The method is the angular-acceleration residual of incremental
fault detection (the INDI loss-of-effectiveness detector of Sun, de Visser, Chu et al.,
INDI_Quadrotor_FTC ``LoeDetector``: predict the angular acceleration from the actuators,
compare with the differentiated rates, estimate each motor's effectiveness), with PX4's
``MotorFailureDetector`` shape (predict from the command, not the faulted sensor; a band; a
debounce; a latch; a gap or NaN resets the filters and the debounce, not the latch).

Model, paper (3) with the body dynamics of (1b), in base_link (FLU; motor layout and spins in
docs/conventions.md). For rotor speeds w_i held over a period::

    tau   = G w^2,   G = [[0, l rho, 0, -l rho], [l rho, 0, -l rho, 0], [-c, c, -c, c]]
    a_hat = I^-1 (tau - w_b x I w_b - w_b x h_r - F_o w_b)              (angular, rad/s^2)
    az_hat = R_33 rho sum(w_i^2) / m - g                                (vertical, odom)

A loss delta_j = 1 - e_j of motor j (effectiveness e_j) removes delta_j times that motor's
column: the residual of the four channels (roll, pitch, yaw acceleration, vertical
acceleration) is, with s_j = -[I^-1 G_j w_j^2; R_33 rho w_j^2 / m] motor j's signature,

    r = [ (w_b(t_k) - w_b(t_k-n)) ; (v_z(t_k) - v_z(t_k-n)) ] / T_w - mean(a_hat, az_hat)
      = delta_j s_j + noise + model error,                 T_w = t_k - t_k-n (the window).

The window mean is the difference of two samples over T_w (it telescopes), so its noise is
that of two gyro samples: sigma_r^2 = 2 sigma_gyro^2 / T_w^2 (+ an unmodelled-disturbance
floor). Two windows run at once: one period (complete losses, fast) and ``slow_window_s``
(partial losses: noise falls as 1/T_w).

Each motor's loss has its own direction: motors 2 and 4 roll the body one way or the other,
1 and 3 pitch it, and 1, 3 against 2, 4 also differ in yaw (docs/conventions.md). With the
channel weights W = diag(1 / sigma_r^2), the weighted least-squares loss of motor j and its
standard deviation are

    delta_j = s_j^T W r / (s_j^T W s_j),    sigma_j = (s_j^T W s_j)^(-1/2),

and the model mismatch (inertia, mass, thrust coefficient off by a relative kappa) can bias
it by at most b_j = sum_c kappa_c |s_jc| W_c |a_ctrl,c| / (s_j^T W s_j), with a_ctrl the
commanded control acceleration: the residual of a wrong inertia lies along the command, so
the bound grows with the manoeuvre instead of being one tuned number. A motor is flagged when

    delta_j - b_j >= threshold_sigma * sigma_j,   delta_j >= min_loss,
    (s_j^T W r)^2 / (s_j^T W s_j) >= isolation_min_share * r^T W r

(the last: its signature explains most of the whitened residual; a residual between two
motors' directions names neither). The flag must hold for the same motor for ``dwell_s``
(one-period window) or ``slow_window_s + dwell_s`` (slow window) before the decision; the
decision latches (a latched partial loss still lets a failure through: it escalates). Why a
one-period dwell suffices: consecutive one-period residuals share
one gyro sample with opposite signs, so one outlier flags opposite motors, never the same
one twice; the Gaussian tail at 5 sigma is 2.9e-7 per sample and motor.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
import enum
import math

import numpy as np
from numpy.typing import ArrayLike

from birotor_control.params import ModelParams
from birotor_node_kit.jit import jit
from birotor_node_kit.shared_parameters import GyroscopicModel

N_MOTORS = 4
MOTOR_NONE = 0
#: The detector's rotor-momentum models: the shared GyroscopicModel, or none (no h_r term).
GYROSCOPE_NONE = 'none'
GYROSCOPIC_MODELS = (GyroscopicModel.CONSISTENT.value, GyroscopicModel.PAPER.value,
                     GYROSCOPE_NONE)
#: A window's (residual, delta, sigma, score, share), (4,) each.
_WindowResult = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


class Decision(enum.IntEnum):
    """What the detector says; numbers are FailureDetectorState.msg DECISION_*."""

    DISABLED = 0  # not running (disabled, or inactive: on the ground, not nominal flight)
    WAITING = 1  # filling its window after a start, a gap or invalid input
    HEALTHY = 2  # no motor flagged
    SUSPECT = 3  # a motor flagged, dwell running
    PARTIAL_LOSS = 4  # latched: a loss in [min_loss, failure_loss)
    FAILURE = 5  # latched: a loss >= failure_loss (propeller lost)

    def __str__(self) -> str:
        return self.name


class Cause(enum.IntEnum):
    """Why the decision is what it is; numbers are FailureDetectorState.msg CAUSE_*."""

    NONE = 0
    FAST_RESIDUAL = 1  # the one-period residual (complete losses)
    SLOW_RESIDUAL = 2  # the slow-window residual (partial losses)
    GAP = 3  # samples further apart than max_gap_s: filters and dwell reset
    INVALID_INPUT = 4  # a non-finite sample or no command: filters and dwell reset
    INACTIVE = 5  # the caller says the model does not hold (on the ground, birotor)

    def __str__(self) -> str:
        return self.name


def decision_to_string(value: int) -> str:
    """Name of a decision number ('FAILURE'), or 'UNKNOWN(<n>)'."""
    try:
        return Decision(value).name
    except ValueError:
        return f'UNKNOWN({value!r})'


def cause_to_string(value: int) -> str:
    """Name of a cause number ('FAST_RESIDUAL'), or 'UNKNOWN(<n>)'."""
    try:
        return Cause(value).name
    except ValueError:
        return f'UNKNOWN({value!r})'


@dataclass(frozen=True)
class FailureDetectorConfig:
    """
    Configuration (SI units; validated, ValueError names the field). ``<= 0`` disables.

    Noise sigmas are those of the odometry (1 sigma, white, per axis): the paper's case B has
    2.7e-3 rad^2/s^2 on the rates (0.052 rad/s) and 2.5e-3 m^2/s^2 on the velocity. The
    disturbance floor is the unmodelled angular acceleration the vehicle meets (gusts): 5
    rad/s^2 is what rotor-thrust fluctuations of 2 % per rotor give on this vehicle (the
    fault-free benchmark flies them; 0.0175 N m of torque over I_x = 3.4e-3 kg m^2).
    """

    control_period_s: float = 0.01  # > 0, s: the sample period
    rate_noise_sigma_rad_s: float = 0.0  # rad/s, gyro noise (<= 0: noise-free rates)
    velocity_noise_sigma_mps: float = 0.0  # m/s, velocity noise (<= 0: noise-free)
    disturbance_rad_s2: float = 5.0  # rad/s^2, 1 sigma unmodelled angular accel. (gusts)
    disturbance_vertical_mps2: float = 0.5  # m/s^2, 1 sigma unmodelled vertical accel.
    inertia_uncertainty: float = 0.25  # relative bound on I (campaign: +-20 %) (<= 0: exact)
    thrust_uncertainty: float = 0.15  # relative bound on rho/m (mass +-10 %) (<= 0: exact)
    threshold_sigma: float = 5.0  # > 0: flag at delta - bias >= this many sigma
    dwell_s: float = 0.01  # s, flag held this long before a decision (<= 0: at once)
    failure_loss: float = 0.5  # (0, 1]: loss at or above = failure (effectiveness < 0.5)
    min_loss: float = 0.15  # smallest loss flagged (<= 0: no lower bound)
    isolation_min_share: float = 0.6  # [0, 1): share of the residual the motor must explain
    slow_window_s: float = 0.1  # s, partial-loss window (<= 0: fast window only)
    max_gap_s: float = 0.015  # s, a longer gap resets filters and dwell (<= 0: no check)
    motor_time_constant_s: float = 0.0  # s, first-order rotor lag in the model (<= 0: none)
    gyroscopic_model: str = 'consistent'  # rotor momentum h_r: consistent | paper | none
    friction_n_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)  # F_o diagonal, N m s
    model: ModelParams = field(default_factory=ModelParams)

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name in ('gyroscopic_model', 'friction_n_m_s', 'model'):
                continue
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                    not math.isfinite(value):
                raise ValueError(f'{f.name} must be a finite number, got {value!r}')
            object.__setattr__(self, f.name, float(value))
        if self.control_period_s <= 0.0:
            raise ValueError(f'control_period_s must be > 0 s, got {self.control_period_s}')
        if self.threshold_sigma <= 0.0:
            raise ValueError(f'threshold_sigma must be > 0, got {self.threshold_sigma}')
        if not 0.0 < self.failure_loss <= 1.0:
            raise ValueError(f'failure_loss must be in (0, 1], got {self.failure_loss}')
        if self.min_loss > self.failure_loss:
            raise ValueError(f'min_loss ({self.min_loss}) must be <= failure_loss '
                             f'({self.failure_loss})')
        if not 0.0 <= self.isolation_min_share < 1.0:
            raise ValueError('isolation_min_share must be in [0, 1), got '
                             f'{self.isolation_min_share}')
        if 0.0 < self.slow_window_s < 2.0 * self.control_period_s - 1e-12:
            raise ValueError('slow_window_s must be <= 0 (off) or >= two control periods, '
                             f'got {self.slow_window_s}')
        if self.gyroscopic_model not in GYROSCOPIC_MODELS:
            raise ValueError(f'gyroscopic_model must be one of {GYROSCOPIC_MODELS}, got '
                             f'{self.gyroscopic_model!r}')
        try:
            friction = tuple(float(v) for v in self.friction_n_m_s)
        except (TypeError, ValueError):
            raise ValueError('friction_n_m_s must be 3 numbers, got '
                             f'{self.friction_n_m_s!r}') from None
        if len(friction) != 3 or not all(math.isfinite(v) and v >= 0.0 for v in friction):
            raise ValueError(f'friction_n_m_s must be 3 finite numbers >= 0, got {friction}')
        object.__setattr__(self, 'friction_n_m_s', friction)
        if not isinstance(self.model, ModelParams):
            raise ValueError(f'model must be a ModelParams, got {self.model!r}')

    @property
    def slow_window_periods(self) -> int:
        """Periods of the slow window (0: off)."""
        if self.slow_window_s <= 0.0:
            return 0
        return int(round(self.slow_window_s / self.control_period_s))


@dataclass(frozen=True)
class DetectorStatus:
    """
    The detector after one update (the content of FailureDetectorState.msg).

    residual: the one-period residual (roll, pitch, yaw in rad/s^2 about base_link x, y, z;
    vertical in m/s^2 along odom z), NaN while waiting. loss_estimate/loss_sigma/score:
    delta_j, sigma_j and (delta_j - b_j) / sigma_j of every motor (index i = motor i + 1), from
    the window that flagged (the fast one when none did). candidate_motor: the motor flagged
    (0: none). motor/effectiveness: the latched decision (0 / 1.0 while healthy);
    decision_time_s: the sample time of the latch (NaN before).
    """

    time_s: float
    decision: Decision
    cause: Cause
    motor: int = MOTOR_NONE
    effectiveness: float = 1.0
    decision_time_s: float = math.nan
    candidate_motor: int = MOTOR_NONE
    residual: tuple[float, float, float, float] = (math.nan,) * 4
    loss_estimate: tuple[float, float, float, float] = (math.nan,) * 4
    loss_sigma: tuple[float, float, float, float] = (math.nan,) * 4
    score: tuple[float, float, float, float] = (math.nan,) * 4
    new_decision: bool = False

    @property
    def latched(self) -> bool:
        """True once a failure is latched (only reset() clears it)."""
        return self.decision in (Decision.PARTIAL_LOSS, Decision.FAILURE)


class _Intervals:
    """The last periods' predictions from the commands held over them (module docstring):
    a ring of dt (s), a_hat and az_hat (4,), |I^-1 tau| and the thrust acceleration (4,), and
    the signatures (4, 4), column j = s_j (motor j + 1 lost completely)."""

    def __init__(self, depth: int) -> None:
        self.depth = depth
        self.dt = np.zeros(depth)
        self.predicted = np.zeros((depth, 4))
        self.control = np.zeros((depth, 4))
        self.signature = np.zeros((depth, 4, 4))
        self.count = 0
        self.head = 0  # next slot

    def clear(self) -> None:
        self.count = 0
        self.head = 0

    def __len__(self) -> int:
        return self.count

    def append(self, dt: float, predicted: np.ndarray, control: np.ndarray,
               signature: np.ndarray) -> None:
        i = self.head
        self.dt[i], self.predicted[i], self.control[i], self.signature[i] = (
            dt, predicted, control, signature)
        self.head = (i + 1) % self.depth
        self.count = min(self.count + 1, self.depth)

    def last(self, n: int) -> np.ndarray:
        """Slot indices of the newest n periods."""
        return (self.head - 1 - np.arange(n)) % self.depth


@dataclass
class _Window:
    """Debounce state of one window."""

    periods: int
    dwell_s: float
    cause: Cause
    motor: int = MOTOR_NONE
    since_s: float = math.nan

    def clear(self) -> None:
        self.motor = MOTOR_NONE
        self.since_s = math.nan


class FailureDetector:
    """
    The detector (see the module docstring). Call :meth:`update` once per sample.

    The latch holds until :meth:`reset`; :meth:`configure` changes the configuration and
    keeps it.
    """

    def __init__(self, config: FailureDetectorConfig | None = None) -> None:
        self._latch: tuple[Decision, Cause, int, float, float] | None = None
        self.configure(config if config is not None else FailureDetectorConfig())

    @property
    def config(self) -> FailureDetectorConfig:
        """The configuration the detector runs with."""
        return self._config

    def configure(self, config: FailureDetectorConfig) -> None:
        """Take a new configuration: filters and dwell restart, the latch is kept."""
        if not isinstance(config, FailureDetectorConfig):
            raise ValueError(f'config must be a FailureDetectorConfig, got {config!r}')
        self._config = cfg = config
        m = cfg.model
        lr, c = m.arm_length_m * m.thrust_coefficient, m.drag_torque_coefficient
        self._g_matrix = np.array([[0.0, lr, 0.0, -lr], [lr, 0.0, -lr, 0.0],
                                   [-c, c, -c, c]])
        self._inertia = np.array(m.inertia_kg_m2)
        self._friction = np.array(cfg.friction_n_m_s)
        ip = m.rotor_inertia_kg_m2
        self._h_coef = (np.zeros(N_MOTORS) if cfg.gyroscopic_model == GYROSCOPE_NONE else
                        ip * np.array(GyroscopicModel(cfg.gyroscopic_model)
                                      .rotor_momentum_signs_flu()))
        self._kappa = np.array([max(cfg.inertia_uncertainty, 0.0)] * 3
                               + [max(cfg.thrust_uncertainty, 0.0)])
        # the noise and floor variances of the rate and vertical channels, per window
        self._variances = (max(cfg.rate_noise_sigma_rad_s, 0.0) ** 2,
                           max(cfg.disturbance_rad_s2, 0.0) ** 2,
                           max(cfg.velocity_noise_sigma_mps, 0.0) ** 2,
                           max(cfg.disturbance_vertical_mps2, 0.0) ** 2)
        self._windows = [_Window(1, max(cfg.dwell_s, 0.0), Cause.FAST_RESIDUAL)]
        n_slow = cfg.slow_window_periods
        if n_slow > 1:
            self._windows.append(_Window(n_slow, max(cfg.dwell_s, 0.0) + cfg.slow_window_s,
                                         Cause.SLOW_RESIDUAL))
        depth = max(w.periods for w in self._windows)
        self._samples: deque = deque(maxlen=depth + 1)  # (t, rates (3,), v_z)
        self._intervals = _Intervals(depth)
        self._rotor_model: np.ndarray | None = None
        self._last_orientation: np.ndarray | None = None

    def reset(self) -> None:
        """Forget everything, the latch too."""
        self._latch = None
        self._restart()

    def _restart(self) -> None:
        """Filters and dwell restart; the latch stays (PX4: gap or NaN)."""
        self._samples.clear()
        self._intervals.clear()
        self._rotor_model = None
        self._last_orientation = None
        for window in self._windows:
            window.clear()

    # --- the update -------------------------------------------------------------------------

    def update(self, t_s: float, orientation_wxyz: Sequence[float] | None,
               angular_velocity_rad_s: Sequence[float] | None,
               velocity_mps: Sequence[float] | None,
               rotor_command_rad_s: Sequence[float] | None,
               active: bool = True) -> DetectorStatus:
        """
        One sample at t_s (s): attitude (base_link -> odom), body rates (FLU, rad/s),
        velocity (odom, m/s), and the rotor speeds (rad/s, motor 1..4) commanded over the
        period that ends at t_s (None: unknown). active False: the model does not hold (on
        the ground, birotor flight): filters reset, nothing decided.
        """
        if not active:
            self._restart()
            return self._status(t_s, Decision.DISABLED, Cause.INACTIVE)
        values = _finite_arrays(t_s, orientation_wxyz, angular_velocity_rad_s, velocity_mps)
        if values is None:
            self._restart()
            return self._status(t_s, Decision.WAITING, Cause.INVALID_INPUT)
        q, rates, velocity = values
        t = float(t_s)
        cfg = self._config
        if self._samples:
            dt = t - self._samples[-1][0]
            if dt <= 0.0 or (cfg.max_gap_s > 0.0 and dt > cfg.max_gap_s):
                self._restart()
                self._push_sample(t, q, rates, velocity)
                return self._status(t, Decision.WAITING, Cause.GAP)
            command = _finite_command(rotor_command_rad_s)
            if command is None:
                self._restart()
                self._push_sample(t, q, rates, velocity)
                return self._status(t, Decision.WAITING, Cause.INVALID_INPUT)
            self._intervals.append(dt, *self._predict(command))
        self._push_sample(t, q, rates, velocity)
        return self._decide(t)

    def _push_sample(self, t: float, q: np.ndarray, rates: np.ndarray,
                     velocity: np.ndarray) -> None:
        self._samples.append((t, rates, float(velocity[2])))
        self._last_orientation = q

    def _predict(self, command: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """a_hat, az_hat and the signatures over the period just ended (module docstring)."""
        cfg, m = self._config, self._config.model
        w = np.minimum(command, m.max_rotor_speed_rad_s)  # command >= 0 (_finite_command)
        if cfg.motor_time_constant_s > 0.0:
            if self._rotor_model is None:
                self._rotor_model = w.copy()
            start = self._rotor_model
            decay = math.exp(-cfg.control_period_s / cfg.motor_time_constant_s)
            end = w + (start - w) * decay
            self._rotor_model = end
            w = 0.5 * (start + end)
        return _predict_kernel(w, self._samples[-1][1], self._g_matrix, self._inertia,
                               self._h_coef, self._friction, _r33(self._last_orientation),
                               m.thrust_coefficient, m.mass_kg, m.gravity_mps2)

    def _decide(self, t: float) -> DetectorStatus:
        if self._latch is not None and self._latch[0] == Decision.FAILURE:
            return self._latched_status(t)
        partial = self._latch is not None  # a partial loss latched: a failure may follow
        fast = self._evaluate(1)
        if fast is None:
            return self._status(t, Decision.WAITING, Cause.NONE)
        shown = fast
        residual = fast[0]
        best: tuple[_Window, int, float] | None = None
        for window in self._windows:
            result = fast if window.periods == 1 else self._evaluate(window.periods)
            if result is None:
                window.clear()
                continue
            flagged = self._flagged(result)
            if flagged == MOTOR_NONE:
                window.clear()
                continue
            if window.motor != flagged:
                window.motor, window.since_s = flagged, t
            shown = result
            loss = float(result[1][flagged - 1])
            if t - window.since_s >= window.dwell_s - 1e-9 * self._config.control_period_s:
                cfg = self._config
                if loss >= cfg.failure_loss:
                    self._latch = (Decision.FAILURE, window.cause, flagged,
                                   max(0.0, 1.0 - loss), t)
                    return self._latched_status(t, result, residual, new=True)
                if window.cause == Cause.SLOW_RESIDUAL and not partial:
                    self._latch = (Decision.PARTIAL_LOSS, window.cause, flagged,
                                   1.0 - loss, t)
                    return self._latched_status(t, result, residual, new=True)
            if best is None:
                best = (window, flagged, loss)
        if partial:
            return self._latched_status(t, shown, residual)
        if best is not None:
            return self._status(t, Decision.SUSPECT, best[0].cause, candidate=best[1],
                                result=shown, residual=residual)
        return self._status(t, Decision.HEALTHY, Cause.NONE, result=shown, residual=residual)

    def _evaluate(self, n: int) -> _WindowResult | None:
        """(residual, delta, sigma, score, share) of the window of n periods, or None."""
        if len(self._intervals) < n:
            return None
        t_end, rates_end, vz_end = self._samples[-1]
        t_start, rates_start, vz_start = self._samples[-1 - n]
        span = t_end - t_start
        ring = self._intervals
        return _window_kernel(
            ring.dt, ring.predicted, ring.control, ring.signature, ring.head, ring.depth, n,
            span, rates_end, rates_start, vz_end - vz_start, *self._variances, self._kappa)

    def _flagged(self, result: _WindowResult) -> int:
        """The motor flagged by one window's result, or 0 (module docstring)."""
        cfg = self._config
        _residual, delta, _sigma, score, share = result
        j = int(np.argmax(score))
        if (score[j] >= cfg.threshold_sigma and delta[j] >= max(cfg.min_loss, 0.0)
                and share[j] >= cfg.isolation_min_share):
            return j + 1
        return MOTOR_NONE

    # --- status -----------------------------------------------------------------------------

    def _status(self, t: float, decision: Decision, cause: Cause, candidate: int = MOTOR_NONE,
                result: _WindowResult | None = None,
                residual: np.ndarray | None = None) -> DetectorStatus:
        if self._latch is not None and decision in (Decision.WAITING, Decision.DISABLED):
            return self._latched_status(t)
        return DetectorStatus(time_s=float(t), decision=decision, cause=cause,
                              candidate_motor=candidate, **_diagnostics(result, residual))

    def _latched_status(self, t: float, result: _WindowResult | None = None,
                        residual: np.ndarray | None = None,
                        new: bool = False) -> DetectorStatus:
        decision, cause, motor, effectiveness, when = self._latch
        return DetectorStatus(time_s=float(t), decision=decision, cause=cause, motor=motor,
                              effectiveness=effectiveness, decision_time_s=when,
                              candidate_motor=motor, new_decision=new,
                              **_diagnostics(result, residual))


def _diagnostics(result: _WindowResult | None, residual: np.ndarray | None) -> dict:
    out = {}
    if residual is not None:
        out['residual'] = tuple(residual.tolist())
    if result is not None:
        _r, delta, sigma, score, _share = result
        out['loss_estimate'] = tuple(delta.tolist())
        out['loss_sigma'] = tuple(sigma.tolist())
        out['score'] = tuple(score.tolist())
    return out


@jit
def _predict_kernel(w: np.ndarray, rates: np.ndarray, g_matrix: np.ndarray,
                    inertia: np.ndarray, h_coef: np.ndarray, friction: np.ndarray, r33: float,
                    thrust_coefficient: float, mass_kg: float, gravity_mps2: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    (a_hat, az_hat) (4,), the control accelerations (|I^-1 tau|, thrust acceleration) (4,)
    and the signatures (4, 4) (column j = s_j) for rotor speeds w (4,) held over a period,
    at body rates (3,) and R_33 (module docstring; scalar loops, compiled when numba is).
    """
    torques = np.empty((3, 4))  # each motor's torque, G w^2
    tau = np.zeros(3)
    thrust_acc = np.empty(4)  # per motor, along odom z
    h_z = 0.0
    for j in range(4):
        w2 = w[j] * w[j]
        for c in range(3):
            torques[c, j] = g_matrix[c, j] * w2
            tau[c] += torques[c, j]
        thrust_acc[j] = r33 * thrust_coefficient * w2 / mass_kg
        h_z += h_coef[j] * w[j]
    # I w_b + h_r, h_r = (0, 0, h_z), and a_hat = I^-1 (tau - w_b x (I w_b + h_r) - F_o w_b)
    m0, m1, m2 = inertia[0] * rates[0], inertia[1] * rates[1], inertia[2] * rates[2] + h_z
    gyro = (rates[1] * m2 - rates[2] * m1, rates[2] * m0 - rates[0] * m2,
            rates[0] * m1 - rates[1] * m0)
    predicted = np.empty(4)
    control = np.empty(4)
    signature = np.empty((4, 4))
    for c in range(3):
        predicted[c] = (tau[c] - gyro[c] - friction[c] * rates[c]) / inertia[c]
        control[c] = abs(tau[c] / inertia[c])
        for j in range(4):
            signature[c, j] = -(torques[c, j] / inertia[c])
    total = thrust_acc.sum()
    predicted[3] = total - gravity_mps2
    control[3] = total
    for j in range(4):
        signature[3, j] = -thrust_acc[j]
    return predicted, control, signature


@jit
def _window_kernel(dt: np.ndarray, predicted_ring: np.ndarray, control_ring: np.ndarray,
                   signature_ring: np.ndarray, head: int, depth: int, n: int, span: float,
                   rates_end: np.ndarray, rates_start: np.ndarray, dvz: float,
                   rate_noise2: float, rate_floor2: float, velocity_noise2: float,
                   velocity_floor2: float, kappa: np.ndarray) -> _WindowResult:
    """
    (residual, delta, sigma, score, share) (4,) each of the window of the newest n periods
    of the ring (module docstring): the dt-weighted mean prediction against the measured
    mean acceleration over span [s], whitened by the channels' noise and floor variances.
    Scalar loops, compiled when numba is.
    """
    predicted = np.zeros(4)
    control = np.zeros(4)
    signature = np.zeros((4, 4))
    for k in range(n):
        i = (head - 1 - k) % depth
        weight = 1.0 if n == 1 else dt[i] / span
        for c in range(4):
            predicted[c] += weight * predicted_ring[i, c]
            control[c] += weight * control_ring[i, c]
            for j in range(4):
                signature[c, j] += weight * signature_ring[i, c, j]
    residual = np.empty(4)
    for c in range(3):
        residual[c] = (rates_end[c] - rates_start[c]) / span - predicted[c]
    residual[3] = dvz / span - predicted[3]
    noise = 2.0 / (span * span)
    w = np.empty(4)
    for c in range(4):
        variance = noise * rate_noise2 + rate_floor2 if c < 3 else \
            noise * velocity_noise2 + velocity_floor2
        w[c] = 1.0 / max(variance, 1e-12)
    energy = 0.0
    for c in range(4):
        energy += residual[c] * (w[c] * residual[c])
    delta = np.empty(4)
    sigma = np.empty(4)
    score = np.empty(4)
    share = np.empty(4)
    for j in range(4):
        information = 0.0
        projection = 0.0
        bias = 0.0
        for c in range(4):
            sw = signature[c, j] * w[c]
            information += sw * signature[c, j]
            projection += sw * residual[c]
            bias += abs(sw) * (kappa[c] * control[c])
        information = max(information, 1e-300)
        delta[j] = projection / information
        sigma[j] = 1.0 / math.sqrt(information)
        score[j] = (delta[j] - bias / information) / sigma[j]
        share[j] = projection * projection / information / max(energy, 1e-300)
    return residual, delta, sigma, score, share


def _r33(q: np.ndarray) -> float:
    """z component of body z in odom, from the quaternion (w, x, y, z)."""
    _w, x, y, _z = q
    return 1.0 - 2.0 * (x * x + y * y)


def _finite_arrays(t_s: float, orientation: ArrayLike | None, rates: ArrayLike | None,
                   velocity: ArrayLike | None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The sample as arrays, the quaternion normalised; None if a value is missing or not
    finite. The checks run on floats (math.isfinite, a tenth of numpy's on these short
    vectors); the norm is np.linalg.norm's own sqrt(q . q)."""
    try:
        t = float(t_s)
        q = np.asarray(orientation, dtype=float).reshape(4)
        w = np.asarray(rates, dtype=float).reshape(3)
        v = np.asarray(velocity, dtype=float).reshape(3)
    except (TypeError, ValueError):
        return None
    if not (math.isfinite(t) and all(map(math.isfinite, q.tolist()))
            and all(map(math.isfinite, w.tolist())) and all(map(math.isfinite, v.tolist()))):
        return None
    norm = math.sqrt(q.dot(q))
    if norm < 0.5:
        return None
    return q / norm, w, v


def _finite_command(command: ArrayLike | None) -> np.ndarray | None:
    """The rotor speeds as an array; None if missing, not finite or negative."""
    if command is None:
        return None
    try:
        u = np.asarray(command, dtype=float).reshape(N_MOTORS)
    except (TypeError, ValueError):
        return None
    speeds = u.tolist()
    if not all(map(math.isfinite, speeds)) or min(speeds) < 0.0:
        return None
    return u


def config_from_mapping(values: dict, vehicle: dict,
                        control_period_s: float) -> FailureDetectorConfig:
    """A configuration from node parameters: ``values`` the detector's fields (friction and
    model excluded), ``vehicle`` a vehicle mapping (birotor_sim/config/*.yaml keys; its
    friction_coefficients are the model's F_o). ValueError names the field."""
    model = ModelParams.from_mapping({k: v for k, v in vehicle.items()
                                      if k != 'friction_coefficients'})
    friction = tuple(vehicle.get('friction_coefficients', (0.0, 0.0, 0.0)))
    known = {f.name for f in fields(FailureDetectorConfig)} - {'model', 'friction_n_m_s',
                                                               'control_period_s'}
    unknown = set(values) - known
    if unknown:
        raise ValueError(f'unknown detector field(s) {sorted(unknown)} (known: {sorted(known)})')
    return FailureDetectorConfig(control_period_s=control_period_s, model=model,
                                 friction_n_m_s=friction, **values)
