"""
Emergency-landing planner: vehicle limits, shortest feasible duration, the landing plan.

Lippiello et al. (2014) assume "such trajectory has been already planned" (Sec. I) and use a
seventh-order polynomial to the landing point (Sec. IV-B, case A: 20 s from [1 1 1] m). Here the
plan starts from the state at the failure (position, velocity, acceleration, jerk) and ends at
rest at the landing point, in a given duration or the shortest one within LandingLimits.

Limits on the reference acceleration a (``odom``, z up, gravity g_vec = [0 0 -g]) follow from
the paper's inversion (7): the thrust points along a - g_vec, so
* tilt of the thrust axis from vertical = atan2(|a_xy|, g + a_z) <= max_tilt_rad, which also
  excludes g + a_z <= 0 (the thrust cannot point down);
* thrust / hover thrust = |a - g_vec| / g <= 1 + thrust_margin (7a divided by m g).
For the paper's vehicle (m = 1.2 kg, rho = 1.8e-5 N s^2, w_max = 630 rad/s) the two remaining
rotors give at most 2 rho w_max^2 = 14.29 N against m g = 11.77 N: thrust_margin <= 0.21, and
some of it must stay free for the pitch torque (4c).

Rest-to-rest segments (start at rest) use closed forms: speed peak 35/16 L / T, acceleration
along the line with peak 84 / (5 sqrt 5) L / T^2 reaching both signs. From a moving state the
duration is searched: T on a geometric grid (ratio <= 1.05) from min_duration_s upwards, then
bisection between the last infeasible and the first feasible grid point, feasibility judged on
sampled peaks (2001 samples; the search keeps a 1e-4 relative margin for the sampling error).
Feasibility in T is not monotone from a moving state (short T: large accelerations; long T: the
initial velocity carries the reference far and may dip below the ground), hence the grid.
"""

from collections.abc import Callable
from dataclasses import dataclass
import enum
import math

import numpy as np
from numpy.typing import ArrayLike

from birotor_planner.polynomial import (
    REST_TO_REST_PEAK_ACCELERATION,
    REST_TO_REST_PEAK_SPEED,
    PolynomialSegment,
)
from birotor_planner.trajectory import Trajectory, as_vector3

#: Default landing point: origin of ``odom``, on the ground [m].
DEFAULT_LANDING_POINT = (0.0, 0.0, 0.0)
#: Default search bounds of the landing duration [s].
DEFAULT_MIN_DURATION_S = 1.0
DEFAULT_MAX_DURATION_S = 100.0
#: Samples over [0, T] used to measure a trajectory's peaks.
PEAK_SAMPLES = 2001
#: Relative margin the duration search keeps below every limit (absorbs peak sampling error).
SEARCH_MARGIN = 1e-4
#: Geometric ratio of the duration grid of the search.
SEARCH_GRID_RATIO = 1.05
#: How far below the floor the sampled lowest height may be (rounding) [m].
FLOOR_TOLERANCE_M = 1e-9


@dataclass(frozen=True)
class LandingLimits:
    """
    Limits on the planned reference (``odom``, SI units). ``math.inf`` disables a limit.

    max_speed_mps: |v| [m/s]. max_acceleration_mps2: |a| [m/s^2]. max_tilt_rad: angle of the
    thrust axis from vertical, in (0, pi/2) [rad]. thrust_margin: thrust above hover available
    to the plan, as a fraction of hover thrust m g (> 0; the paper's vehicle has ~0.21 in
    total). gravity_mps2: g [m/s^2] (paper: 9.81). max_undershoot_m: how far the reference may
    go below the lower of the start and landing heights [m] (0: never below; a moving start can
    otherwise overshoot into the ground).
    """

    max_speed_mps: float = 1.0
    max_acceleration_mps2: float = 1.5
    max_tilt_rad: float = math.radians(20.0)
    thrust_margin: float = 0.15
    gravity_mps2: float = 9.81
    max_undershoot_m: float = 0.0

    def __post_init__(self) -> None:
        positive = ('max_speed_mps', 'max_acceleration_mps2', 'thrust_margin', 'gravity_mps2')
        for name in positive:
            value = getattr(self, name)
            if math.isnan(value) or value <= 0.0:
                raise ValueError(f'LandingLimits.{name} must be > 0, got {value}')
        if not math.isfinite(self.gravity_mps2):
            raise ValueError(f'LandingLimits.gravity_mps2 must be finite, got {self.gravity_mps2}')
        if not 0.0 < self.max_tilt_rad < math.pi / 2.0:
            raise ValueError(
                f'LandingLimits.max_tilt_rad must be in (0, pi/2), got {self.max_tilt_rad}'
            )
        if math.isnan(self.max_undershoot_m) or self.max_undershoot_m < 0.0:
            raise ValueError(
                f'LandingLimits.max_undershoot_m must be >= 0, got {self.max_undershoot_m}'
            )

    @property
    def max_thrust_ratio(self) -> float:
        """Largest thrust / hover thrust, 1 + thrust_margin."""
        return 1.0 + self.thrust_margin


#: Default limits: gentle enough for the birotor (the paper's cases peak at 0.2 m/s, 0.03 m/s^2).
DEFAULT_LIMITS = LandingLimits()


class InfeasibleReason(enum.Enum):
    """Why no landing plan was returned."""

    NON_FINITE_INPUT = 'non_finite_input'
    INVALID_ARGUMENT = 'invalid_argument'
    INITIAL_STATE_OUTSIDE_LIMITS = 'initial_state_outside_limits'
    OUT_OF_REACH = 'out_of_reach'
    DURATION_VIOLATES_LIMITS = 'duration_violates_limits'

    def __str__(self) -> str:
        return self.value


class InfeasiblePlanError(ValueError):
    """No plan satisfies the request; ``reason`` says why, the message says by how much."""

    def __init__(self, message: str, reason: InfeasibleReason) -> None:
        super().__init__(f'{reason}: {message}')
        self.reason = reason


@dataclass(frozen=True)
class TrajectoryPeaks:
    """
    Extremes of a sampled trajectory: max speed [m/s], max |a| [m/s^2], max thrust tilt
    from vertical [rad], max thrust / hover thrust [-], min height z [m, odom].
    """

    max_speed_mps: float
    max_acceleration_mps2: float
    max_tilt_rad: float
    max_thrust_ratio: float
    min_z_m: float


@dataclass(frozen=True)
class LimitViolation:
    """
    One violated limit: ``quantity`` exceeds (for the lowest height: undercuts) ``limit``.

    ``limit_name`` is the LandingLimits field that sets the limit.
    """

    quantity: str
    value: float
    limit: float
    unit: str
    limit_name: str

    def __str__(self) -> str:
        relation = '<' if self.quantity == 'lowest height' else '>'
        value = f'{self.value:.4g} {self.unit}'
        return f'{self.quantity} {value} {relation} {self.limit:.4g} {self.unit}'


def tilt_and_thrust_ratio(
    acceleration: ArrayLike, gravity_mps2: float = 9.81
) -> tuple[np.ndarray, np.ndarray]:
    """
    Thrust tilt from vertical [rad] and thrust / hover thrust for accelerations (N, 3) [odom].

    From (7): thrust along a - g_vec, g_vec = [0 0 -g]: tilt = atan2(|a_xy|, g + a_z) in
    [0, pi], ratio = |a - g_vec| / g.
    """
    a = np.atleast_2d(np.asarray(acceleration, dtype=float))
    specific_force = a + np.array([0.0, 0.0, gravity_mps2])
    tilt = np.arctan2(np.linalg.norm(a[:, :2], axis=1), specific_force[:, 2])
    ratio = np.linalg.norm(specific_force, axis=1) / gravity_mps2
    return tilt, ratio


def trajectory_peaks(
    trajectory: Trajectory, gravity_mps2: float = 9.81, n_samples: int = PEAK_SAMPLES
) -> TrajectoryPeaks:
    """Peaks of ``trajectory`` over ``n_samples`` equally spaced times in [0, duration_s]."""
    samples = trajectory.sample_uniform(n_samples)
    tilt, ratio = tilt_and_thrust_ratio(samples.acceleration, gravity_mps2)
    return TrajectoryPeaks(
        max_speed_mps=float(np.max(np.linalg.norm(samples.velocity, axis=1))),
        max_acceleration_mps2=float(np.max(np.linalg.norm(samples.acceleration, axis=1))),
        max_tilt_rad=float(np.max(tilt)),
        max_thrust_ratio=float(np.max(ratio)),
        min_z_m=float(np.min(samples.position[:, 2])),
    )


def limit_violations(
    peaks: TrajectoryPeaks,
    limits: LandingLimits,
    floor_z_m: float | None = None,
    slack: float = 1e-9,
) -> tuple[LimitViolation, ...]:
    """
    Limits of ``limits`` that ``peaks`` break; empty if none.

    A peak violates when it exceeds limit (1 + slack) (slack < 0 demands a margin); the thrust
    is compared as thrust / hover - 1 against thrust_margin. With
    ``floor_z_m`` [m] the lowest height must be >= floor_z_m - FLOOR_TOLERANCE_M.
    """
    checks = (
        ('speed', peaks.max_speed_mps, limits.max_speed_mps, 'm/s', 'max_speed_mps'),
        ('acceleration', peaks.max_acceleration_mps2, limits.max_acceleration_mps2, 'm/s^2',
         'max_acceleration_mps2'),
        ('tilt', peaks.max_tilt_rad, limits.max_tilt_rad, 'rad', 'max_tilt_rad'),
        ('thrust above hover', peaks.max_thrust_ratio - 1.0, limits.thrust_margin, 'hover',
         'thrust_margin'),
    )
    found = [
        LimitViolation(quantity, value, limit, unit, name)
        for quantity, value, limit, unit, name in checks
        if value > limit * (1.0 + slack)
    ]
    if floor_z_m is not None and peaks.min_z_m < floor_z_m - FLOOR_TOLERANCE_M:
        found.append(
            LimitViolation('lowest height', peaks.min_z_m, floor_z_m, 'm', 'max_undershoot_m')
        )
    return tuple(found)


def rest_to_rest_min_duration(
    displacement: ArrayLike, limits: LandingLimits
) -> tuple[float, str]:
    """
    Shortest T [s] of a rest-to-rest segment over ``displacement`` [m, odom] within ``limits``.

    Closed form (L = |d|, unit direction e, acceleration a = e alpha with alpha over
    [-A, A], A = 84/(5 sqrt 5) L / T^2):
    speed 35/16 L / T <= v_max; A <= a_max;
    tilt: A |e_xy| <= tan(theta_max) (g - A |e_z|) -> A <= g tan / (|e_xy| + tan |e_z|);
    thrust: A^2 + 2 A g |e_z| + g^2 <= (1 + m)^2 g^2 -> A <= g (sqrt(e_z^2 + (1 + m)^2 - 1)
    - |e_z|). Returns (T, LandingLimits field name of the binding limit); (0, 'none') for a
    zero displacement.
    """
    delta = as_vector3(displacement, 'displacement')
    distance = float(np.linalg.norm(delta))
    if distance == 0.0:
        return 0.0, 'none'
    e = delta / distance
    horizontal = float(np.hypot(e[0], e[1]))
    vertical = abs(float(e[2]))
    g = limits.gravity_mps2
    tan_tilt = math.tan(limits.max_tilt_rad)
    ratio = limits.max_thrust_ratio
    accel_bounds = {
        'max_acceleration_mps2': limits.max_acceleration_mps2,
        'max_tilt_rad': g * tan_tilt / (horizontal + tan_tilt * vertical),
        'thrust_margin': g * (math.sqrt(vertical**2 + ratio**2 - 1.0) - vertical),
    }
    candidates = {
        'max_speed_mps': REST_TO_REST_PEAK_SPEED * distance / limits.max_speed_mps,
    }
    for name, bound in accel_bounds.items():
        candidates[name] = math.sqrt(REST_TO_REST_PEAK_ACCELERATION * distance / bound)
    binding = max(candidates, key=candidates.get)
    return candidates[binding], binding


def shortest_duration(
    build: Callable[[float], Trajectory],
    limits: LandingLimits,
    min_duration_s: float,
    max_duration_s: float,
    floor_z_m: float | None = None,
) -> tuple[float, str]:
    """
    Shortest T in [min_duration_s, max_duration_s] with ``build(T)`` within ``limits``.

    Grid-then-bisection search of the module docstring (a feasible window narrower than the
    5 % grid step can be missed). Returns (T, what binds: the LandingLimits field name of the
    limit broken just below T, or 'min_duration_s').
    Raises InfeasiblePlanError(OUT_OF_REACH) naming the violations at max_duration_s.
    """
    if not 0.0 < min_duration_s <= max_duration_s < math.inf:
        raise ValueError(
            f'need 0 < min_duration_s <= max_duration_s < inf, got {min_duration_s}, '
            f'{max_duration_s}'
        )

    def violations(duration_s: float) -> tuple[LimitViolation, ...]:
        peaks = trajectory_peaks(build(duration_s), limits.gravity_mps2)
        return limit_violations(peaks, limits, floor_z_m, slack=-SEARCH_MARGIN)

    n_steps = max(1, math.ceil(math.log(max_duration_s / min_duration_s)
                               / math.log(SEARCH_GRID_RATIO)))
    grid = np.geomspace(min_duration_s, max_duration_s, n_steps + 1)
    if not violations(grid[0]):
        return float(grid[0]), 'min_duration_s'
    for lower, upper in zip(grid[:-1], grid[1:], strict=True):
        if violations(upper):
            continue
        low, high = float(lower), float(upper)
        while high - low > 1e-9 * high:
            mid = 0.5 * (low + high)
            if violations(mid):
                low = mid
            else:
                high = mid
        return high, violations(low)[0].limit_name
    broken = '; '.join(str(v) for v in violations(grid[-1]))
    raise InfeasiblePlanError(
        f'no duration in [{min_duration_s:.3g}, {max_duration_s:.3g}] s keeps the trajectory '
        f'within the limits (at {max_duration_s:.3g} s: {broken})',
        InfeasibleReason.OUT_OF_REACH,
    )


@dataclass(frozen=True)
class _LandingRequest:
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    landing_point: np.ndarray
    limits: LandingLimits
    min_duration_s: float
    max_duration_s: float

    @property
    def floor_z_m(self) -> float:
        lowest = min(float(self.position[2]), float(self.landing_point[2]))
        return lowest - self.limits.max_undershoot_m

    @property
    def at_rest(self) -> bool:
        return not (np.any(self.velocity) or np.any(self.acceleration) or np.any(self.jerk))

    def build(self, duration_s: float) -> PolynomialSegment:
        return PolynomialSegment.from_boundary(
            self.position, self.velocity, self.acceleration, self.jerk,
            self.landing_point, None, None, None, duration_s,
        )


def _request(
    position: ArrayLike,
    velocity: ArrayLike,
    acceleration: ArrayLike,
    jerk: ArrayLike,
    landing_point: ArrayLike,
    limits: LandingLimits,
    min_duration_s: float,
    max_duration_s: float,
) -> _LandingRequest:
    vectors = {}
    named = (('position', position), ('velocity', velocity), ('acceleration', acceleration),
             ('jerk', jerk), ('landing_point', landing_point))
    for name, value in named:
        try:
            vectors[name] = as_vector3(value, name)
        except (TypeError, ValueError) as error:
            reason = InfeasibleReason.INVALID_ARGUMENT
            if 'finite' in str(error):
                reason = InfeasibleReason.NON_FINITE_INPUT
            raise InfeasiblePlanError(str(error), reason) from error
    if not isinstance(limits, LandingLimits):
        raise InfeasiblePlanError(
            f'limits must be LandingLimits, got {type(limits).__name__}',
            InfeasibleReason.INVALID_ARGUMENT,
        )
    bounds = (float(min_duration_s), float(max_duration_s))
    if not all(math.isfinite(b) for b in bounds):
        raise InfeasiblePlanError(
            f'duration bounds must be finite, got {bounds}', InfeasibleReason.NON_FINITE_INPUT
        )
    if not 0.0 < bounds[0] <= bounds[1]:
        raise InfeasiblePlanError(
            f'need 0 < min_duration_s <= max_duration_s, got {bounds}',
            InfeasibleReason.INVALID_ARGUMENT,
        )
    return _LandingRequest(limits=limits, min_duration_s=bounds[0], max_duration_s=bounds[1],
                           **vectors)


def _initial_state_violations(request: _LandingRequest) -> tuple[LimitViolation, ...]:
    tilt, ratio = tilt_and_thrust_ratio(request.acceleration, request.limits.gravity_mps2)
    peaks = TrajectoryPeaks(
        max_speed_mps=float(np.linalg.norm(request.velocity)),
        max_acceleration_mps2=float(np.linalg.norm(request.acceleration)),
        max_tilt_rad=float(tilt[0]),
        max_thrust_ratio=float(ratio[0]),
        min_z_m=float(request.position[2]),
    )
    return limit_violations(peaks, request.limits)


def _shortest(request: _LandingRequest) -> tuple[float, str]:
    initial = _initial_state_violations(request)
    if initial:
        raise InfeasiblePlanError(
            'the state at the failure already exceeds the limits ('
            + '; '.join(str(v) for v in initial)
            + '): relax LandingLimits or give duration_s',
            InfeasibleReason.INITIAL_STATE_OUTSIDE_LIMITS,
        )
    if request.at_rest:
        duration, binding = rest_to_rest_min_duration(
            request.landing_point - request.position, request.limits
        )
        if duration <= request.min_duration_s:
            return request.min_duration_s, 'min_duration_s'
        if duration > request.max_duration_s:
            distance = float(np.linalg.norm(request.landing_point - request.position))
            raise InfeasiblePlanError(
                f'landing point {request.landing_point.tolist()} m is {distance:.3g} m away: '
                f'within the limits the landing takes {duration:.4g} s (bound by {binding}) '
                f'> max_duration_s = {request.max_duration_s:.4g} s',
                InfeasibleReason.OUT_OF_REACH,
            )
        return duration, binding
    return shortest_duration(
        request.build, request.limits, request.min_duration_s, request.max_duration_s,
        request.floor_z_m,
    )


def shortest_feasible_duration(
    position: ArrayLike,
    velocity: ArrayLike = (0.0, 0.0, 0.0),
    acceleration: ArrayLike = (0.0, 0.0, 0.0),
    landing_point: ArrayLike = DEFAULT_LANDING_POINT,
    limits: LandingLimits = DEFAULT_LIMITS,
    *,
    jerk: ArrayLike = (0.0, 0.0, 0.0),
    min_duration_s: float = DEFAULT_MIN_DURATION_S,
    max_duration_s: float = DEFAULT_MAX_DURATION_S,
) -> float:
    """
    Shortest landing duration [s] from the given state (``odom``, SI) within ``limits``.

    At rest: closed form (rest_to_rest_min_duration), floored at min_duration_s. Moving:
    grid-then-bisection search (shortest_duration). Raises InfeasiblePlanError.
    """
    request = _request(position, velocity, acceleration, jerk, landing_point, limits,
                       min_duration_s, max_duration_s)
    return _shortest(request)[0]


@dataclass(frozen=True)
class LandingPlan:
    """
    An emergency-landing reference: ``trajectory`` (a PolynomialSegment in ``odom`` from the
    state at the failure to rest at the landing point), its ``duration_s`` [s], sampled
    ``peaks`` and ``limiting_factor`` (the binding limit, 'min_duration_s' or 'given').
    """

    trajectory: Trajectory
    duration_s: float
    peaks: TrajectoryPeaks
    limiting_factor: str


def plan_emergency_landing(
    position: ArrayLike,
    velocity: ArrayLike = (0.0, 0.0, 0.0),
    acceleration: ArrayLike = (0.0, 0.0, 0.0),
    landing_point: ArrayLike = DEFAULT_LANDING_POINT,
    limits: LandingLimits = DEFAULT_LIMITS,
    duration_s: float | None = None,
    min_duration_s: float = DEFAULT_MIN_DURATION_S,
    max_duration_s: float = DEFAULT_MAX_DURATION_S,
    *,
    jerk: ArrayLike = (0.0, 0.0, 0.0),
) -> LandingPlan:
    """
    Seventh-order landing from the current state to rest at ``landing_point``.

    position [m], velocity [m/s], acceleration [m/s^2], jerk [m/s^3] (default 0) of the vehicle
    at the failure, landing_point [m] (default: odom origin, on the ground), all ``odom``.
    The trajectory starts exactly at that state (continuity of the reference at the switch) and
    ends with zero velocity, acceleration and jerk (paper Sec. IV-B). ``duration_s`` given: used
    as is (any value > 0) and checked against ``limits``; None: the shortest feasible duration
    in [min_duration_s, max_duration_s]. Raises InfeasiblePlanError (a ValueError) with a
    ``reason`` on non-finite input, an initial state already outside the limits, a landing
    point out of reach, or a given duration that breaks a limit.
    """
    request = _request(position, velocity, acceleration, jerk, landing_point, limits,
                       min_duration_s, max_duration_s)
    if duration_s is None:
        duration, binding = _shortest(request)
    else:
        duration = float(duration_s)
        if math.isnan(duration) or math.isinf(duration):
            raise InfeasiblePlanError(
                f'duration_s must be finite, got {duration_s}', InfeasibleReason.NON_FINITE_INPUT
            )
        if duration <= 0.0:
            raise InfeasiblePlanError(
                f'duration_s must be > 0, got {duration_s}', InfeasibleReason.INVALID_ARGUMENT
            )
        binding = 'given'
    trajectory = request.build(duration)
    peaks = trajectory_peaks(trajectory, limits.gravity_mps2)
    broken = limit_violations(peaks, limits, request.floor_z_m)
    if broken:
        raise InfeasiblePlanError(
            f'a landing in {duration:.4g} s breaks the limits: '
            + '; '.join(str(v) for v in broken),
            InfeasibleReason.DURATION_VIOLATES_LIMITS,
        )
    return LandingPlan(trajectory, duration, peaks, binding)
