"""
Trajectory interface of the planner: sampled points, the abstract base and time chaining.

Every trajectory is a reference for the position controller of Lippiello, Ruggiero, Serra
(2014): position, velocity and acceleration feed (8) and (14)-(16) as p_d, dp_d, ddp_d; jerk and
snap are given for feedforward/filters (the paper differentiates theta_d numerically, Sec.
III-D). All vectors are in the world frame ``odom`` (z up, docs/conventions.md), SI units:
m, m/s, m/s^2, m/s^3, m/s^4. Time ``t`` is seconds since the start of the trajectory.

Hold convention: for ``t > duration_s`` a trajectory returns its final position with zero
velocity, acceleration, jerk and snap; for ``t < 0`` it returns its initial position with zero
derivatives (before it starts the reference is "stay where the trajectory starts").
"""

from abc import ABC, abstractmethod
import bisect
from collections.abc import Sequence
from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import ArrayLike

#: Number of stacked derivative orders: position, velocity, acceleration, jerk, snap.
N_ORDERS = 5


def as_vector3(value: ArrayLike | None, name: str) -> np.ndarray:
    """
    Return ``value`` as a finite float ndarray of shape (3,) (``None`` -> zeros).

    Raises ValueError naming ``name`` if the shape is wrong or a component is NaN/inf.
    """
    if value is None:
        return np.zeros(3)
    vector = np.array(value, dtype=float).reshape(-1)
    if vector.shape != (3,):
        raise ValueError(f'{name} must have 3 components, got shape {np.shape(value)}')
    if not np.all(np.isfinite(vector)):
        raise ValueError(f'{name} must be finite, got {vector.tolist()}')
    return vector


def check_duration(duration_s: float, name: str = 'duration_s', allow_zero: bool = False) -> float:
    """Return ``duration_s`` as float if finite and > 0 (>= 0 with ``allow_zero``), else raise."""
    value = float(duration_s)
    if not np.isfinite(value) or value < 0.0 or (value == 0.0 and not allow_zero):
        bound = '>= 0' if allow_zero else '> 0'
        raise ValueError(f'{name} must be finite and {bound} s, got {duration_s}')
    return value


@dataclass(frozen=True, eq=False)
class TrajectoryPoint:
    """
    One reference sample in ``odom``: each field is an ndarray of shape (3,).

    position [m], velocity [m/s], acceleration [m/s^2], jerk [m/s^3], snap [m/s^4].
    """

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    snap: np.ndarray


@dataclass(frozen=True, eq=False)
class TrajectorySamples:
    """
    Vectorised samples in ``odom``: ``times_s`` has shape (N,), every other field (N, 3).

    Units as in TrajectoryPoint. ``derivatives`` stacks them as (5, N, 3).
    """

    times_s: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    snap: np.ndarray

    def __len__(self) -> int:
        return int(self.times_s.shape[0])

    @property
    def derivatives(self) -> np.ndarray:
        """Position..snap stacked, shape (5, N, 3)."""
        return np.stack([self.position, self.velocity, self.acceleration, self.jerk, self.snap])

    def point(self, index: int) -> TrajectoryPoint:
        """Sample ``index`` as a TrajectoryPoint."""
        return TrajectoryPoint(*(field[index].copy() for field in self.derivatives))


class Trajectory(ABC):
    """
    A reference trajectory in ``odom`` defined on [0, duration_s], held outside.

    Subclasses implement ``duration_s``, ``start_position``, ``end_position`` and
    ``_evaluate`` (times already inside [0, duration_s]); ``sample``/``sample_many`` add the
    hold convention of the module docstring.
    """

    @property
    @abstractmethod
    def duration_s(self) -> float:
        """Duration of the motion [s]."""

    @property
    @abstractmethod
    def start_position(self) -> np.ndarray:
        """Position at t = 0, shape (3,) [m, odom]."""

    @property
    @abstractmethod
    def end_position(self) -> np.ndarray:
        """Position at t = duration_s (held afterwards), shape (3,) [m, odom]."""

    @abstractmethod
    def _evaluate(self, times_s: np.ndarray) -> np.ndarray:
        """Derivatives 0..4 at ``times_s`` (shape (N,), inside [0, duration_s]): (5, N, 3)."""

    def derivatives_at(self, times_s: ArrayLike) -> np.ndarray:
        """
        Position..snap at ``times_s`` (any shape, flattened to (N,)) with the hold: (5, N, 3).

        Raises ValueError if a time is NaN or infinite.
        """
        times = np.array(times_s, dtype=float).reshape(-1)
        if not np.all(np.isfinite(times)):
            raise ValueError('trajectory sample times must be finite')
        duration = self.duration_s
        inside = (times >= 0.0) & (times <= duration)
        if times.shape[0] and inside.all():  # (the landing planner's checks): no hold to fill in
            return self._evaluate(times)
        out = np.zeros((N_ORDERS, times.shape[0], 3))
        if np.any(inside):
            out[:, inside] = self._evaluate(times[inside])
        out[0, times < 0.0] = self.start_position
        out[0, times > duration] = self.end_position
        return out

    def sample(self, t_s: float) -> TrajectoryPoint:
        """Reference at time ``t_s`` [s] (held outside [0, duration_s]).

        derivatives_at for one time, without its masks (the planner samples once per control
        period): the same values.
        """
        t = float(t_s)
        if not math.isfinite(t):
            raise ValueError('trajectory sample times must be finite')
        if 0.0 <= t <= self.duration_s:
            return TrajectoryPoint(*self._evaluate(np.array([t]))[:, 0])
        values = np.zeros((N_ORDERS, 3))
        values[0] = self.start_position if t < 0.0 else self.end_position
        return TrajectoryPoint(*values)

    def sample_many(self, times_s: ArrayLike) -> TrajectorySamples:
        """Reference at every time of ``times_s`` [s], vectorised (for plots and paths)."""
        times = np.array(times_s, dtype=float).reshape(-1)
        values = self.derivatives_at(times)
        return TrajectorySamples(times, *values)

    def sample_uniform(self, n_samples: int) -> TrajectorySamples:
        """``n_samples`` >= 2 samples equally spaced over [0, duration_s], ends included."""
        if n_samples < 2:
            raise ValueError(f'n_samples must be >= 2, got {n_samples}')
        return self.sample_many(np.linspace(0.0, self.duration_s, n_samples))


class FixedEndsTrajectory(Trajectory):
    """A trajectory whose duration and end positions are known when it is built."""

    def __init__(self, start: np.ndarray, end: np.ndarray, duration_s: float) -> None:
        self._start = np.array(start, dtype=float)
        self._end = np.array(end, dtype=float)
        self._duration_s = float(duration_s)

    @property
    def duration_s(self) -> float:
        """Duration of the trajectory, s."""
        return self._duration_s

    @property
    def start_position(self) -> np.ndarray:
        """Position at t = 0, m (odom)."""
        return self._start.copy()

    @property
    def end_position(self) -> np.ndarray:
        """Position at the end, m (odom)."""
        return self._end.copy()


class HoldTrajectory(FixedEndsTrajectory):
    """
    Stay at ``position`` [m, odom] for ``duration_s`` >= 0 s (hover, dwell, steady state).

    The paper's steady-state phases after each landing (Sec. IV-B: 10 s in case A, 5 s in C).
    """

    def __init__(self, position: ArrayLike, duration_s: float = 0.0) -> None:
        position = as_vector3(position, 'position')
        super().__init__(position, position, check_duration(duration_s, allow_zero=True))

    def _evaluate(self, times_s: np.ndarray) -> np.ndarray:
        out = np.zeros((N_ORDERS, times_s.shape[0], 3))
        out[0] = self._start
        return out


class PiecewiseTrajectory(Trajectory):
    """
    Pieces chained in time: piece i runs on [start_times_s[i], start_times_s[i] + T_i].

    At a join time the later piece is evaluated. With ``continuity_tolerance`` (default 1e-6,
    absolute in SI units) the constructor checks that position, velocity and acceleration of
    consecutive pieces agree at every join and raises ValueError otherwise; pass None to skip
    (e.g. on purpose a velocity step). Jerk and snap are not checked.
    """

    def __init__(
        self, pieces: Sequence[Trajectory], continuity_tolerance: float | None = 1e-6
    ) -> None:
        self._pieces = tuple(pieces)
        if not self._pieces:
            raise ValueError('PiecewiseTrajectory needs at least one piece')
        durations = np.array([piece.duration_s for piece in self._pieces], dtype=float)
        self._durations = durations
        self._starts = np.concatenate(([0.0], np.cumsum(durations)[:-1]))
        self._start_list = self._starts.tolist()
        self._duration_list = durations.tolist()
        self._duration_s = float(np.sum(durations))
        if continuity_tolerance is not None:
            self._check_continuity(float(continuity_tolerance))

    def _check_continuity(self, tolerance: float) -> None:
        names = ('position', 'velocity', 'acceleration')
        for index in range(len(self._pieces) - 1):
            before = self._pieces[index]
            after = self._pieces[index + 1]
            end = before._evaluate(np.array([before.duration_s]))[:3, 0]
            start = after._evaluate(np.array([0.0]))[:3, 0]
            for name, a, b in zip(names, end, start, strict=True):
                gap = float(np.linalg.norm(a - b))
                if gap > tolerance:
                    raise ValueError(
                        f'{name} jumps by {gap:.3g} at the join of pieces {index} and '
                        f'{index + 1} (t = {self._starts[index + 1]:.6g} s): '
                        f'{a.tolist()} -> {b.tolist()}'
                    )

    @property
    def pieces(self) -> tuple[Trajectory, ...]:
        """The chained pieces, in time order."""
        return self._pieces

    @property
    def start_times_s(self) -> np.ndarray:
        """Start time of each piece [s], shape (n_pieces,)."""
        return self._starts.copy()

    @property
    def duration_s(self) -> float:
        """Duration of the trajectory, s."""
        return self._duration_s

    @property
    def start_position(self) -> np.ndarray:
        """Position at t = 0, m (odom)."""
        return self._pieces[0].start_position

    @property
    def end_position(self) -> np.ndarray:
        """Position at the end, m (odom)."""
        return self._pieces[-1].end_position

    def _evaluate(self, times_s: np.ndarray) -> np.ndarray:
        if times_s.shape[0] == 1:  # one sample (the planner's per-period call): no masks
            t = float(times_s[0])
            i = min(max(bisect.bisect_right(self._start_list, t) - 1, 0), len(self._pieces) - 1)
            local = min(max(t - self._start_list[i], 0.0), self._duration_list[i])
            return self._pieces[i]._evaluate(np.array([local]))
        out = np.empty((N_ORDERS, times_s.shape[0], 3))
        index = np.searchsorted(self._starts, times_s, side='right') - 1
        index = np.clip(index, 0, len(self._pieces) - 1)
        if times_s.shape[0] > 1 and np.all(index[1:] >= index[:-1]):
            # increasing times (sample_uniform: the landing planner's checks, the path):
            # each piece's times are one slice, no masks (the same values)
            bounds = np.searchsorted(index, np.arange(len(self._pieces) + 1)).tolist()
            for i in range(len(self._pieces)):
                a, b = bounds[i], bounds[i + 1]
                if b > a:
                    local = np.clip(times_s[a:b] - self._starts[i], 0.0, self._durations[i])
                    out[:, a:b] = self._pieces[i]._evaluate(local)
            return out
        for i in np.unique(index):
            mask = index == i
            local = np.clip(times_s[mask] - self._starts[i], 0.0, self._durations[i])
            out[:, mask] = self._pieces[i]._evaluate(local)
        return out
