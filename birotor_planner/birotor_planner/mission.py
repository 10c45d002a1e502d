"""
Nominal mission: hover at a point or visit waypoints with rest-to-rest segments.

Before the failure the vehicle flies a nominal reference; each leg is the paper's
rest-to-rest seventh-order segment (Lippiello et al. 2014, Sec. IV-B), so the reference is
continuous up to jerk at every waypoint, followed by an optional dwell. Positions in ``odom``
[m], times [s].
"""

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from birotor_planner.landing import DEFAULT_LIMITS, LandingLimits, rest_to_rest_min_duration
from birotor_planner.polynomial import PolynomialSegment
from birotor_planner.trajectory import (
    HoldTrajectory,
    PiecewiseTrajectory,
    Trajectory,
    as_vector3,
    check_duration,
)

#: Shortest leg when the duration is derived from the limits [s].
DEFAULT_MIN_SEGMENT_DURATION_S = 1.0


def _per_item(
    value: float | Sequence[float], count: int, name: str, allow_zero: bool
) -> list[float]:
    """``value`` (one number or ``count`` numbers) as ``count`` checked durations [s]."""
    values = np.asarray(value, dtype=float)
    values = np.full(count, float(values)) if values.ndim == 0 else values.reshape(-1)
    if values.shape != (count,):
        raise ValueError(f'{name} needs 1 or {count} values, got {np.size(value)}')
    return [check_duration(v, name, allow_zero=allow_zero) for v in values]


def nominal_mission(
    waypoints: ArrayLike,
    durations_s: float | Sequence[float] | None = None,
    limits: LandingLimits | None = None,
    dwell_s: float | Sequence[float] = 0.0,
    min_segment_duration_s: float = DEFAULT_MIN_SEGMENT_DURATION_S,
) -> Trajectory:
    """
    Reference through ``waypoints`` [m, odom]: shape (3,) (a hover point) or (N, 3).

    The first waypoint is where the reference starts. Leg i goes rest-to-rest from waypoint i
    to i + 1 in ``durations_s`` (one value for all legs or N - 1 values) or, if None, in the
    shortest duration within ``limits`` (default DEFAULT_LIMITS; closed form, at least
    ``min_segment_duration_s``). ``dwell_s`` (one value or N values, >= 0) is a hold at each
    waypoint after arriving, the first included (so a hover point with dwell_s = 30 is a
    30 s hover). After the end the last waypoint is held.
    """
    points = np.array(waypoints, dtype=float)
    if points.ndim == 1:
        points = points[None, :]
    if points.ndim != 2 or points.shape[1] != 3 or points.shape[0] == 0:
        raise ValueError(f'waypoints must have shape (3,) or (N, 3), got {np.shape(waypoints)}')
    points = np.array([as_vector3(p, f'waypoints[{i}]') for i, p in enumerate(points)])
    count = points.shape[0]
    dwells = _per_item(dwell_s, count, 'dwell_s', allow_zero=True)
    if durations_s is not None:
        legs = _per_item(durations_s, count - 1, 'durations_s', allow_zero=False)
    else:
        floor = check_duration(min_segment_duration_s, 'min_segment_duration_s')
        chosen = DEFAULT_LIMITS if limits is None else limits
        legs = [
            max(floor, rest_to_rest_min_duration(b - a, chosen)[0])
            for a, b in zip(points[:-1], points[1:], strict=True)
        ]
    pieces: list[Trajectory] = []
    for index in range(count):
        if index > 0:
            pieces.append(
                PolynomialSegment.rest_to_rest(points[index - 1], points[index], legs[index - 1])
            )
        if dwells[index] > 0.0:
            pieces.append(HoldTrajectory(points[index], dwells[index]))
    if not pieces:
        return HoldTrajectory(points[0], 0.0)
    if len(pieces) == 1:
        return pieces[0]
    return PiecewiseTrajectory(pieces)
