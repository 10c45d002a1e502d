"""
Seventh-order polynomial segments, the paper's trajectory law (Sec. IV-B, case studies A-C).

A seventh-order polynomial has 8 coefficients: position, velocity, acceleration and jerk at
both ends. Lippiello et al. (2014) use it rest-to-rest ("initial and final linear velocities
and accelerations are put to zero"); here the general boundary conditions are also solved, to
start an emergency landing from the state of the vehicle when the propeller breaks.

Conditioning: the polynomial is written in normalised time tau = t / T in [0, 1],
p(t) = sum_k c_k tau^k, so the coefficients c_k [m] are O(distance + |v0| T + |a0| T^2 + ...)
and the end conditions are a fixed, exactly inverted 4x4 system (no T^k in a matrix); the
n-th time derivative is (d^n p / d tau^n) / T^n. This is accurate to ~1e-15 relative for any
T in 0.5..100 s (and well beyond).
"""

import numpy as np
from numpy.typing import ArrayLike

from birotor_node_kit.jit import jit
from birotor_planner.trajectory import (
    N_ORDERS,
    FixedEndsTrajectory,
    as_vector3,
    check_duration,
)

#: Inverse of the end-condition matrix [[1, 1, 1, 1], [4, 5, 6, 7], [12, 20, 30, 42],
#: [24, 60, 120, 210]] (value, d/dtau, d2/dtau2, d3/dtau3 of tau^4..tau^7 at tau = 1), exact.
END_CONDITION_INVERSE = np.array(
    [
        [35.0, -15.0, 5.0 / 2.0, -1.0 / 6.0],
        [-84.0, 39.0, -7.0, 1.0 / 2.0],
        [70.0, -34.0, 13.0 / 2.0, -1.0 / 2.0],
        [-20.0, 10.0, -2.0, 1.0 / 6.0],
    ]
)

#: Rest-to-rest profile h(tau) = 35 tau^4 - 84 tau^5 + 70 tau^6 - 20 tau^7, h(0) = 0, h(1) = 1.
REST_TO_REST_PROFILE = np.array([0.0, 0.0, 0.0, 0.0, 35.0, -84.0, 70.0, -20.0])
#: max h'(tau) = 140 tau^3 (1 - tau)^3 at tau = 1/2: peak speed = 35/16 * distance / T.
REST_TO_REST_PEAK_SPEED = 35.0 / 16.0
#: max |h''(tau)| = 420 tau^2 (1 - tau)^2 |1 - 2 tau|, at 1 - 2 tau = 1/sqrt(5):
#: peak acceleration = 84 / (5 sqrt 5) * distance / T^2 (about 7.513).
REST_TO_REST_PEAK_ACCELERATION = 84.0 / (5.0 * np.sqrt(5.0))
#: max |h'''(tau)| at tau = 1/2: peak jerk = 105/2 * distance / T^3.
REST_TO_REST_PEAK_JERK = 105.0 / 2.0


def septic_coefficients(
    p0: np.ndarray,
    v0: np.ndarray,
    a0: np.ndarray,
    j0: np.ndarray,
    p1: np.ndarray,
    v1: np.ndarray,
    a1: np.ndarray,
    j1: np.ndarray,
    duration_s: float,
) -> np.ndarray:
    """
    Normalised-time coefficients c_0..c_7 (shape (8, d)) meeting the boundary conditions.

    Inputs are arrays of one shape (d,) in SI units; ``duration_s`` = T > 0 [s]. The start
    fixes c_0..c_3 (c_k = T^k x0^(k) / k!); the end gives 4 linear equations in c_4..c_7,
    solved with END_CONDITION_INVERSE.
    """
    T = duration_s
    c0 = p0
    c1 = v0 * T
    c2 = a0 * T**2 / 2.0
    c3 = j0 * T**3 / 6.0
    residual = np.stack(
        [
            p1 - (c0 + c1 + c2 + c3),
            v1 * T - (c1 + 2.0 * c2 + 3.0 * c3),
            a1 * T**2 - (2.0 * c2 + 6.0 * c3),
            j1 * T**3 - 6.0 * c3,
        ]
    )
    high = END_CONDITION_INVERSE @ residual
    return np.concatenate([np.stack([c0, c1, c2, c3]), high])


class Polynomial7:
    """
    Seventh-order polynomial of any dimension d in normalised time (vectorised evaluation).

    ``coefficients`` has shape (8,) or (8, d): p(t) = sum_k c_k (t / T)^k. ``evaluate``
    returns derivatives 0..4 with respect to t, shape (5, N, d). It extrapolates outside
    [0, T]; holding is the Trajectory wrapper's job.
    """

    def __init__(self, coefficients: ArrayLike, duration_s: float) -> None:
        coeffs = np.array(coefficients, dtype=float)
        if coeffs.ndim == 1:
            coeffs = coeffs[:, None]
        if coeffs.ndim != 2 or coeffs.shape[0] != 8:
            raise ValueError(f'coefficients must have shape (8,) or (8, d), got {coeffs.shape}')
        if not np.all(np.isfinite(coeffs)):
            raise ValueError('polynomial coefficients must be finite')
        self._duration_s = check_duration(duration_s)
        self._coefficients = coeffs
        derivative_coeffs = [coeffs]
        for _ in range(1, N_ORDERS):
            previous = derivative_coeffs[-1]
            powers = np.arange(1, previous.shape[0], dtype=float)[:, None]
            derivative_coeffs.append(previous[1:] * powers)
        # Every order's coefficients in one zero-padded table (order, power, d), so that one
        # Horner pass evaluates all five orders: the leading zeros of a derivative add exact
        # zeros, the rest is the same arithmetic as a Horner pass per order.
        self._table = np.zeros((N_ORDERS, 8, coeffs.shape[1]))
        for order, table in enumerate(derivative_coeffs):
            self._table[order, :table.shape[0]] = table
        self._time_scale = np.array([self._duration_s**order for order in range(N_ORDERS)])

    @property
    def duration_s(self) -> float:
        """T [s]."""
        return self._duration_s

    @property
    def coefficients(self) -> np.ndarray:
        """c_0..c_7 in normalised time, shape (8, d) (a copy)."""
        return self._coefficients.copy()

    @property
    def dimension(self) -> int:
        """d."""
        return int(self._coefficients.shape[1])

    def evaluate(self, times_s: ArrayLike) -> np.ndarray:
        """Derivatives 0..4 with respect to t at ``times_s`` (flattened to (N,)): (5, N, d)."""
        times = np.array(times_s, dtype=float).reshape(-1)
        return _horner(self._table, self._time_scale, times / self._duration_s)


@jit
def _horner(table: np.ndarray, time_scale: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """
    Every order of the table (order, power, d) at the normalised times tau (N,), one Horner
    pass each (highest power first), divided by T^order: (order, N, d). Scalar loops,
    compiled when numba is (the planner's setpoint every period, the landing planner's
    checks over hundreds of samples).
    """
    n_orders, n_powers, dimension = table.shape
    out = np.empty((n_orders, tau.shape[0], dimension))
    for order in range(n_orders):
        for k in range(tau.shape[0]):
            t = tau[k]
            for d in range(dimension):
                value = table[order, n_powers - 1, d]
                for power in range(n_powers - 2, -1, -1):
                    value = value * t + table[order, power, d]
                out[order, k, d] = value / time_scale[order]
    return out


class PolynomialSegment(FixedEndsTrajectory):
    """
    A seventh-order polynomial trajectory in ``odom`` on [0, duration_s] (paper Sec. IV-B).

    Build with ``rest_to_rest`` (cases A and B) or ``from_boundary`` (emergency landing from
    a moving state). Boundary values are met to rounding (~1e-15 relative).
    """

    def __init__(self, coefficients: ArrayLike, duration_s: float) -> None:
        """Coefficients c_0..c_7 in normalised time, shape (8, 3) [m]; duration_s > 0 [s]."""
        self._polynomial = Polynomial7(coefficients, duration_s)
        if self._polynomial.dimension != 3:
            raise ValueError('PolynomialSegment needs coefficients of shape (8, 3)')
        super().__init__(self._polynomial.evaluate([0.0])[0, 0],
                         self._polynomial.evaluate([duration_s])[0, 0],
                         self._polynomial.duration_s)

    @classmethod
    def rest_to_rest(
        cls, p0: ArrayLike, p1: ArrayLike, duration_s: float
    ) -> 'PolynomialSegment':
        """
        Straight segment p0 -> p1 [m, odom] in ``duration_s`` [s], at rest at both ends.

        p(t) = p0 + (p1 - p0) h(t / T), h = 35 tau^4 - 84 tau^5 + 70 tau^6 - 20 tau^7: zero
        velocity, acceleration and jerk at both ends (paper, case A: "a seventh-order
        polynomial has been employed ... initial and final linear velocities and accelerations
        are put to zero").
        """
        start = as_vector3(p0, 'p0')
        delta = as_vector3(p1, 'p1') - start
        check_duration(duration_s)
        coeffs = np.outer(REST_TO_REST_PROFILE, delta)
        coeffs[0] = start
        return cls(coeffs, duration_s)

    @classmethod
    def from_boundary(
        cls,
        p0: ArrayLike,
        v0: ArrayLike | None,
        a0: ArrayLike | None,
        j0: ArrayLike | None,
        p1: ArrayLike,
        v1: ArrayLike | None,
        a1: ArrayLike | None,
        j1: ArrayLike | None,
        duration_s: float,
    ) -> 'PolynomialSegment':
        """
        Segment with position/velocity/acceleration/jerk given at both ends (None = zero).

        Units m, m/s, m/s^2, m/s^3 in ``odom``; ``duration_s`` > 0 [s]. Raises ValueError on
        non-finite input.
        """
        T = check_duration(duration_s)
        coeffs = septic_coefficients(
            as_vector3(p0, 'p0'),
            as_vector3(v0, 'v0'),
            as_vector3(a0, 'a0'),
            as_vector3(j0, 'j0'),
            as_vector3(p1, 'p1'),
            as_vector3(v1, 'v1'),
            as_vector3(a1, 'a1'),
            as_vector3(j1, 'j1'),
            T,
        )
        return cls(coeffs, T)

    @property
    def polynomial(self) -> Polynomial7:
        """The underlying normalised-time polynomial."""
        return self._polynomial


    def _evaluate(self, times_s: np.ndarray) -> np.ndarray:
        return self._polynomial.evaluate(times_s)


def rest_to_rest_law(distance: float, duration_s: float) -> Polynomial7:
    """Scalar rest-to-rest law s(t) from 0 to ``distance`` in ``duration_s`` (e.g. arclength)."""
    value = float(distance)
    if not np.isfinite(value):
        raise ValueError(f'distance must be finite, got {distance}')
    return Polynomial7(REST_TO_REST_PROFILE * value, duration_s)
