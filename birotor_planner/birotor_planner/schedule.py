"""The reference of the whole flight: one source of setpoints, nominal mission then landing.

Plain Python (no ROS); the planner node calls it once per control period. A `ReferenceSchedule`
holds the active trajectory with the time it started (absolute, s), its phase and a plan id:

* the nominal mission (a hover point or waypoints) from t = 0;
* the recovery after a late detection (`hold_recovery`): the position of the switch held at
  zero velocity while the birotor law rights the vehicle, until the landing is planned;
* the emergency landing, planned at the mode switch (or at the end of the recovery) from the
  state of that moment (`plan_landing`), or a fixed trajectory given up front (the paper's
  case studies);
* after a trajectory ends its final point is held (phase HOLD once a landing has ended).

`plan_landing` never leaves the vehicle without a reference: when the plan within the limits
is infeasible (e.g. the vehicle moves fast away from the landing point), it tries the limits
relaxed by `fallback_relaxation`, then a fixed-duration segment that ignores the limits, and
says which one it used. A re-plan request (`replan`) from the operator is different: an
infeasible request is refused and the current plan stays.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import enum
import math

import numpy as np
from numpy.typing import ArrayLike

from birotor_planner.landing import (
    InfeasiblePlanError,
    LandingLimits,
    plan_emergency_landing,
)
from birotor_planner.trajectory import HoldTrajectory, Trajectory, TrajectoryPoint


class Phase(enum.IntEnum):
    """Setpoint phase; numbers match birotor_msgs/TrajectorySetpoint PHASE_*."""

    NOMINAL = 0
    EMERGENCY_LANDING = 1
    HOLD = 2
    RECOVERY = 3


@dataclass(frozen=True)
class ScheduledPoint:
    """A setpoint: the trajectory sample, its phase and the id of the plan it comes from."""

    point: TrajectoryPoint
    phase: Phase
    plan_id: int


@dataclass(frozen=True)
class PlanReport:
    """How a landing was planned: duration, what limited it, and whether a fallback was used."""

    duration_s: float
    limiting_factor: str
    fallback: str  # '' (none), 'relaxed limits' or 'fixed duration, limits ignored'


class ReferenceSchedule:
    """The active trajectory and its start time (see the module docstring)."""

    def __init__(self, nominal: Trajectory, limits: LandingLimits,
                 landing_point: ArrayLike = (0.0, 0.0, 0.0),
                 fallback_relaxation: float = 2.0,
                 fallback_duration_s: float = 10.0) -> None:
        if not (math.isfinite(fallback_relaxation) and fallback_relaxation >= 1.0):
            raise ValueError(f'fallback_relaxation must be >= 1, got {fallback_relaxation}')
        if not (math.isfinite(fallback_duration_s) and fallback_duration_s > 0.0):
            raise ValueError(f'fallback_duration_s must be > 0, got {fallback_duration_s}')
        self._trajectory = nominal
        self._start_s = 0.0
        self._phase = Phase.NOMINAL
        self._plan_id = 0
        self._limits = limits
        self._landing_point = np.asarray(landing_point, dtype=float)
        self._relaxation = fallback_relaxation
        self._fallback_duration_s = fallback_duration_s

    @property
    def trajectory(self) -> Trajectory:
        """The trajectory flown now."""
        return self._trajectory

    @property
    def start_time_s(self) -> float:
        """Sim time at which the trajectory starts, s."""
        return self._start_s

    @property
    def phase(self) -> Phase:
        """The phase the schedule is in."""
        return self._phase

    @property
    def plan_id(self) -> int:
        """Id of the plan flown (changes with every new plan)."""
        return self._plan_id

    @property
    def landing_point(self) -> np.ndarray:
        """Where the trajectory ends, m (odom)."""
        return self._landing_point.copy()

    def sample(self, t_s: float) -> ScheduledPoint:
        """The setpoint at absolute time t_s; HOLD once a landing trajectory has ended."""
        local = t_s - self._start_s
        ended = local > self._trajectory.duration_s
        phase = Phase.HOLD if ended and self._phase == Phase.EMERGENCY_LANDING else self._phase
        return ScheduledPoint(self._trajectory.sample(local), phase, self._plan_id)

    def use_landing_trajectory(self, trajectory: Trajectory, start_s: float) -> None:
        """Fly a landing trajectory given up front (the paper's cases), from start_s."""
        self._set(trajectory, start_s, Phase.EMERGENCY_LANDING)

    def hold_recovery(self, t0_s: float, position: ArrayLike) -> None:
        """Hold position (odom, m) at zero velocity from t0_s on (phase RECOVERY)."""
        point = np.asarray(position, dtype=float)
        if point.shape != (3,) or not np.all(np.isfinite(point)):
            raise ValueError(f'hold_recovery: position must be 3 finite numbers, got {position!r}')
        self._set(HoldTrajectory(point), t0_s, Phase.RECOVERY)

    def plan_landing(self, t0_s: float, position: ArrayLike, velocity: ArrayLike,
                     acceleration: ArrayLike = (0.0, 0.0, 0.0),
                     duration_s: float | None = None) -> PlanReport:
        """Plan from the state at t0_s (odom) to rest at the landing point; never fails."""
        attempts = (
            ('', self._limits, duration_s),
            ('relaxed limits', _relaxed(self._limits, self._relaxation), duration_s),
            ('fixed duration, limits ignored', _no_limits(self._limits),
             duration_s or self._fallback_duration_s),
        )
        last_error: InfeasiblePlanError | None = None
        for fallback, limits, duration in attempts:
            try:
                plan = plan_emergency_landing(position, velocity, acceleration,
                                              self._landing_point, limits, duration)
            except InfeasiblePlanError as error:
                if error.reason.name in ('NON_FINITE_INPUT', 'INVALID_ARGUMENT'):
                    raise
                last_error = error
                continue
            self._set(plan.trajectory, t0_s, Phase.EMERGENCY_LANDING)
            return PlanReport(plan.duration_s, plan.limiting_factor, fallback)
        assert last_error is not None
        raise last_error

    def replan(self, t0_s: float, position: ArrayLike, velocity: ArrayLike,
               landing_point: ArrayLike, duration_s: float | None = None) -> PlanReport:
        """Operator re-plan to a new landing point; InfeasiblePlanError keeps the plan."""
        plan = plan_emergency_landing(position, velocity, (0.0, 0.0, 0.0), landing_point,
                                      self._limits, duration_s)
        self._landing_point = np.asarray(landing_point, dtype=float)
        self._set(plan.trajectory, t0_s, Phase.EMERGENCY_LANDING)
        return PlanReport(plan.duration_s, plan.limiting_factor, '')

    def _set(self, trajectory: Trajectory, start_s: float, phase: Phase) -> None:
        self._trajectory = trajectory
        self._start_s = float(start_s)
        self._phase = phase
        self._plan_id += 1


def _relaxed(limits: LandingLimits, factor: float) -> LandingLimits:
    return replace(limits, max_speed_mps=limits.max_speed_mps * factor,
                   max_acceleration_mps2=limits.max_acceleration_mps2 * factor)


def _no_limits(limits: LandingLimits) -> LandingLimits:
    return replace(limits, max_speed_mps=math.inf, max_acceleration_mps2=math.inf,
                   max_tilt_rad=math.radians(89.0), thrust_margin=1e6,
                   max_undershoot_m=math.inf)
