"""
Geometric paths (line, circular arc) and their traversal with a seventh-order arclength law.

Case study C of Lippiello et al. (2014, Sec. IV-B) plans "a semi-circle ... to avoid the
obstacle" with "a seventh-order polynomial ... for arclength parameterization", initial and
final velocity and acceleration zero, then a straight line. Here each path piece is traversed
by its own rest-to-rest law s(t) = L h(t / T) (h of polynomial.REST_TO_REST_PROFILE), so every
piece starts and ends at rest and chaining pieces in time (PiecewiseTrajectory) is continuous
in position, velocity, acceleration and jerk whatever the angle between the pieces.

A path p(s) is parameterised by arclength s in [0, length_m] [m], in ``odom``; its s-derivatives
are combined with those of s(t) by the chain rule (Faa di Bruno) up to snap.
"""

from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import ArrayLike

from birotor_planner.polynomial import rest_to_rest_law
from birotor_planner.trajectory import (
    N_ORDERS,
    FixedEndsTrajectory,
    as_vector3,
    check_duration,
)

#: Tolerance [m, or dimensionless for unit vectors] of the geometric checks below.
GEOMETRY_TOLERANCE = 1e-9


class Path(ABC):
    """A curve p(s) in ``odom`` parameterised by arclength s in [0, length_m] [m]."""

    @property
    @abstractmethod
    def length_m(self) -> float:
        """Arclength L [m]."""

    @abstractmethod
    def derivatives(self, s_m: ArrayLike) -> np.ndarray:
        """d^k p / ds^k for k = 0..4 at ``s_m`` (flattened to (N,)): shape (5, N, 3)."""

    def point(self, s_m: float) -> np.ndarray:
        """p(s) [m], shape (3,)."""
        return self.derivatives([s_m])[0, 0]

    @property
    def start(self) -> np.ndarray:
        """p(0) [m]."""
        return self.point(0.0)

    @property
    def end(self) -> np.ndarray:
        """p(L) [m]."""
        return self.point(self.length_m)


class LinePath(Path):
    """Straight line from ``start`` to ``end`` [m, odom]; p(s) = start + s u, u unit."""

    def __init__(self, start: ArrayLike, end: ArrayLike) -> None:
        self._start = as_vector3(start, 'start')
        self._end = as_vector3(end, 'end')
        delta = self._end - self._start
        self._length = float(np.linalg.norm(delta))
        self._direction = delta / self._length if self._length > 0.0 else np.zeros(3)

    @property
    def length_m(self) -> float:
        """Arc length of the path, m."""
        return self._length

    @property
    def direction(self) -> np.ndarray:
        """Unit direction u (zeros for a zero-length line)."""
        return self._direction.copy()

    @property
    def start(self) -> np.ndarray:
        """Position at arc length 0, m (odom)."""
        return self._start.copy()

    @property
    def end(self) -> np.ndarray:
        """Position at the end of the path, m (odom)."""
        return self._end.copy()

    def distance_to(self, points: ArrayLike) -> np.ndarray:
        """Distance [m] of ``points`` (N, 3) to the infinite line through the segment."""
        rel = np.atleast_2d(np.asarray(points, dtype=float)) - self._start
        along = rel @ self._direction
        return np.linalg.norm(rel - along[:, None] * self._direction, axis=1)

    def derivatives(self, s_m: ArrayLike) -> np.ndarray:
        """Position and its derivatives in arc length at s_m, shape (N_ORDERS, len(s_m), 3)."""
        s = np.array(s_m, dtype=float).reshape(-1)
        out = np.zeros((N_ORDERS, s.shape[0], 3))
        out[0] = self._start + s[:, None] * self._direction
        out[1] = self._direction
        return out


class ArcPath(Path):
    """
    Circular arc: p(s) = c + r (cos(s / r) u + sin(s / r) w), s in [0, r sweep_rad].

    ``centre`` c [m, odom], ``radius_m`` r > 0, ``start_direction`` u (unit: the start is
    c + r u), ``sweep_direction`` w (unit, perpendicular to u: the arc leaves the start
    towards c + r w), ``sweep_rad`` in (0, 2 pi]. The plane normal is u x w.
    """

    def __init__(
        self,
        centre: ArrayLike,
        radius_m: float,
        start_direction: ArrayLike,
        sweep_direction: ArrayLike,
        sweep_rad: float,
    ) -> None:
        self._centre = as_vector3(centre, 'centre')
        self._radius = float(radius_m)
        if not np.isfinite(self._radius) or self._radius <= 0.0:
            raise ValueError(f'radius_m must be finite and > 0, got {radius_m}')
        self._sweep = float(sweep_rad)
        if not np.isfinite(self._sweep) or not 0.0 < self._sweep <= 2.0 * np.pi:
            raise ValueError(f'sweep_rad must be in (0, 2 pi], got {sweep_rad}')
        u = as_vector3(start_direction, 'start_direction')
        w = as_vector3(sweep_direction, 'sweep_direction')
        for name, vector in (('start_direction', u), ('sweep_direction', w)):
            if abs(np.linalg.norm(vector) - 1.0) > GEOMETRY_TOLERANCE:
                raise ValueError(f'{name} must be a unit vector, got {vector.tolist()}')
        if abs(float(u @ w)) > GEOMETRY_TOLERANCE:
            raise ValueError('sweep_direction must be perpendicular to start_direction')
        self._u = u
        self._w = w

    @property
    def centre(self) -> np.ndarray:
        """c [m]."""
        return self._centre.copy()

    @property
    def radius_m(self) -> float:
        """r [m]."""
        return self._radius

    @property
    def start_direction(self) -> np.ndarray:
        """u."""
        return self._u.copy()

    @property
    def sweep_direction(self) -> np.ndarray:
        """w."""
        return self._w.copy()

    @property
    def normal(self) -> np.ndarray:
        """Unit normal of the arc's plane, u x w."""
        return np.cross(self._u, self._w)

    @property
    def sweep_rad(self) -> float:
        """Swept angle [rad]."""
        return self._sweep

    @property
    def length_m(self) -> float:
        """Arc length of the path, m."""
        return self._radius * self._sweep

    def distance_to_circle(self, points: ArrayLike) -> np.ndarray:
        """Distance [m] of ``points`` (N, 3) to the full circle carrying the arc."""
        rel = np.atleast_2d(np.asarray(points, dtype=float)) - self._centre
        normal = self.normal
        height = rel @ normal
        in_plane = np.linalg.norm(rel - height[:, None] * normal, axis=1)
        return np.hypot(height, in_plane - self._radius)

    def derivatives(self, s_m: ArrayLike) -> np.ndarray:
        """Position and its derivatives in arc length at s_m, shape (N_ORDERS, len(s_m), 3)."""
        s = np.array(s_m, dtype=float).reshape(-1)
        angle = s / self._radius
        out = np.empty((N_ORDERS, s.shape[0], 3))
        for order in range(N_ORDERS):
            # d^k/ds^k of r cos(s / r) = r^(1 - k) cos(s / r + k pi / 2), same for sin.
            phase = angle + order * np.pi / 2.0
            scale = self._radius ** (1 - order)
            out[order] = scale * (
                np.cos(phase)[:, None] * self._u + np.sin(phase)[:, None] * self._w
            )
        out[0] += self._centre
        return out


def default_bulge_direction(
    p_start: ArrayLike, p_centre: ArrayLike, landing_point: ArrayLike | None = None
) -> np.ndarray:
    """
    Default side of a semicircle with diameter from ``p_start`` through ``p_centre``.

    Horizontal and pointing away from the landing point: the xy part of
    (p_centre - landing_point) (landing point default: odom origin), made perpendicular to
    the diameter and normalised; if that vanishes, (1, 1, 0) / sqrt(2), then x, then y.
    """
    start = as_vector3(p_start, 'p_start')
    centre = as_vector3(p_centre, 'p_centre')
    landing = as_vector3(landing_point, 'landing_point')
    axis = start - centre
    axis /= np.linalg.norm(axis)
    away = centre - landing
    away[2] = 0.0
    candidates = (away, np.array([1.0, 1.0, 0.0]), np.array([1.0, 0.0, 0.0]),
                  np.array([0.0, 1.0, 0.0]))
    for candidate in candidates:
        perpendicular = candidate - (candidate @ axis) * axis
        norm = np.linalg.norm(perpendicular)
        if norm > 1e-6 * max(1.0, np.linalg.norm(candidate)):
            return perpendicular / norm
    raise AssertionError('unreachable: x and y cannot both be parallel to the diameter')


def semicircle_through(
    p1: ArrayLike,
    p2: ArrayLike,
    p3: ArrayLike,
    bulge_direction: ArrayLike | None = None,
    landing_point: ArrayLike | None = None,
) -> ArcPath:
    """
    Semicircle from ``p1`` to ``p3`` around ``p2``, as printed for the paper's case C.

    The paper's points p1 = [0.5 0.5 1], p2 = [0.5 0.5 0.5], p3 = [0.5 0.5 0] m are collinear:
    p1-p3 is the diameter and p2 its midpoint, the centre, where the obstacle (Fig. 6's
    asterisk) is; so the arc keeps the radius |p1 - p3| / 2 from it. Three collinear points do
    not fix the plane: ``bulge_direction`` (unit, perpendicular to the diameter) is the
    direction from p2 to the middle of the arc, away from the obstacle. Default
    (``default_bulge_direction``): horizontal, away from ``landing_point`` (odom origin).
    Raises ValueError if p2 is not the midpoint of p1-p3 (1e-9 m) or the direction is not
    perpendicular to the diameter.
    """
    start = as_vector3(p1, 'p1')
    middle = as_vector3(p2, 'p2')
    end = as_vector3(p3, 'p3')
    centre = 0.5 * (start + end)
    radius = 0.5 * float(np.linalg.norm(end - start))
    if radius <= GEOMETRY_TOLERANCE:
        raise ValueError('p1 and p3 must differ: they are the ends of the diameter')
    if np.linalg.norm(middle - centre) > GEOMETRY_TOLERANCE:
        raise ValueError(
            f'p2 {middle.tolist()} must be the midpoint {centre.tolist()} of p1-p3 '
            '(the centre of the semicircle, where the obstacle is)'
        )
    u = (start - centre) / radius
    if bulge_direction is None:
        w = default_bulge_direction(start, centre, landing_point)
    else:
        w = as_vector3(bulge_direction, 'bulge_direction')
        norm = np.linalg.norm(w)
        if norm == 0.0:
            raise ValueError('bulge_direction must not be zero')
        w = w / norm
        if abs(float(w @ u)) > GEOMETRY_TOLERANCE:
            raise ValueError(
                f'bulge_direction {w.tolist()} must be perpendicular to the diameter '
                f'{(-u).tolist()}'
            )
    return ArcPath(centre, radius, u, w, np.pi)


class ArclengthTrajectory(FixedEndsTrajectory):
    """
    Traverse ``path`` with the rest-to-rest seventh-order law s(t) = L h(t / T).

    ``duration_s`` = T > 0 [s]. Speed |v| = ds/dt, peak 35/16 L / T at t = T / 2; velocity,
    acceleration and jerk are zero at both ends (paper, case C). Output in ``odom``.
    """

    def __init__(self, path: Path, duration_s: float) -> None:
        self._path = path
        self._law = rest_to_rest_law(path.length_m, check_duration(duration_s))
        super().__init__(path.start, path.end, self._law.duration_s)

    @property
    def path(self) -> Path:
        """The traversed path."""
        return self._path

    def arclength(self, times_s: ArrayLike) -> np.ndarray:
        """s and its time derivatives 1..4 at ``times_s`` in [0, T]: shape (5, N) [m, m/s...]."""
        return self._law.evaluate(times_s)[:, :, 0]

    def _evaluate(self, times_s: np.ndarray) -> np.ndarray:
        s0, s1, s2, s3, s4 = (value[:, None] for value in self.arclength(times_s))
        f = self._path.derivatives(np.clip(s0[:, 0], 0.0, self._path.length_m))
        out = np.empty((N_ORDERS, times_s.shape[0], 3))
        out[0] = f[0]
        out[1] = f[1] * s1
        out[2] = f[2] * s1**2 + f[1] * s2
        out[3] = f[3] * s1**3 + 3.0 * f[2] * s1 * s2 + f[1] * s3
        out[4] = (
            f[4] * s1**4
            + 6.0 * f[3] * s1**2 * s2
            + f[2] * (3.0 * s2**2 + 4.0 * s1 * s3)
            + f[1] * s4
        )
        return out
