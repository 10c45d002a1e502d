"""Trajectory chaining: continuity at joins, join semantics, hold, validation."""

import numpy as np
import pytest

from birotor_planner.paths import ArclengthTrajectory, ArcPath, LinePath
from birotor_planner.polynomial import PolynomialSegment
from birotor_planner.trajectory import HoldTrajectory, PiecewiseTrajectory


def chain():
    return PiecewiseTrajectory([
        PolynomialSegment.rest_to_rest((0, 0, 1), (1, 0, 1), 2.0),
        HoldTrajectory((1, 0, 1), 1.5),
        ArclengthTrajectory(ArcPath((1, 1, 1), 1.0, (0, -1, 0), (1, 0, 0), np.pi / 2), 3.0),
        ArclengthTrajectory(LinePath((2, 1, 1), (0, 0, 0)), 4.0),
        HoldTrajectory((0, 0, 0), 0.0),
    ])


def test_durations_and_start_times():
    trajectory = chain()
    assert trajectory.duration_s == pytest.approx(10.5)
    np.testing.assert_allclose(trajectory.start_times_s, [0.0, 2.0, 3.5, 6.5, 10.5])
    np.testing.assert_allclose(trajectory.start_position, (0, 0, 1))
    np.testing.assert_allclose(trajectory.end_position, (0, 0, 0), atol=1e-12)


@pytest.mark.parametrize('join_s', [2.0, 3.5, 6.5])
def test_continuity_across_joins(join_s):
    trajectory = chain()
    before = trajectory.sample(join_s - 1e-9)
    at = trajectory.sample(join_s)
    after = trajectory.sample(join_s + 1e-9)
    for a, b in ((before, at), (at, after)):
        np.testing.assert_allclose(a.position, b.position, atol=1e-9)
        np.testing.assert_allclose(a.velocity, b.velocity, atol=1e-9)
        np.testing.assert_allclose(a.acceleration, b.acceleration, atol=1e-9)
        np.testing.assert_allclose(a.jerk, b.jerk, atol=1e-7)


def test_piece_is_evaluated_in_local_time():
    trajectory = chain()
    arc_piece = trajectory.pieces[2]
    for local in (0.0, 0.7, 1.5, 3.0):
        np.testing.assert_allclose(trajectory.sample(3.5 + local).position,
                                   arc_piece.sample(local).position, atol=1e-12)


def test_hold_after_end_and_before_start():
    trajectory = chain()
    end = trajectory.sample(50.0)
    np.testing.assert_allclose(end.position, (0, 0, 0), atol=1e-12)
    np.testing.assert_array_equal(end.velocity, 0.0)
    start = trajectory.sample(-1.0)
    np.testing.assert_allclose(start.position, (0, 0, 1))
    np.testing.assert_array_equal(start.acceleration, 0.0)


def test_discontinuous_pieces_rejected():
    a = PolynomialSegment.rest_to_rest((0, 0, 0), (1, 0, 0), 1.0)
    b = PolynomialSegment.rest_to_rest((1, 0.1, 0), (2, 0, 0), 1.0)
    with pytest.raises(ValueError, match='position jumps'):
        PiecewiseTrajectory([a, b])
    moving = PolynomialSegment.from_boundary((1, 0, 0), (1, 0, 0), None, None, (2, 0, 0), None,
                                             None, None, 1.0)
    with pytest.raises(ValueError, match='velocity jumps'):
        PiecewiseTrajectory([a, moving])
    PiecewiseTrajectory([a, moving], continuity_tolerance=None)  # allowed on purpose


def test_empty_and_invalid():
    with pytest.raises(ValueError):
        PiecewiseTrajectory([])
    with pytest.raises(ValueError):
        HoldTrajectory((0, 0, np.nan), 1.0)
    with pytest.raises(ValueError):
        HoldTrajectory((0, 0, 0), -1.0)
    with pytest.raises(ValueError):
        chain().sample_many([0.0, np.inf])


def test_sample_uniform_covers_duration():
    samples = chain().sample_uniform(22)
    assert samples.times_s[0] == 0.0 and samples.times_s[-1] == pytest.approx(10.5)
    assert samples.position.shape == (22, 3)
    assert samples.derivatives.shape == (5, 22, 3)


def test_sample_is_derivatives_at_bit_for_bit():
    """sample() takes a shortcut for one time (no masks); the values must not change."""
    trajectory = chain()
    rng = np.random.default_rng(11)
    joins = np.cumsum([0.0, 2.0, 1.5, 3.0, 4.0])
    times = [*rng.uniform(-1.0, trajectory.duration_s + 1.0, 500), *joins, -0.0]
    for t in times:
        expected = trajectory.derivatives_at([t])[:, 0]
        point = trajectory.sample(t)
        got = np.array([point.position, point.velocity, point.acceleration, point.jerk,
                        point.snap])
        np.testing.assert_array_equal(got, expected, err_msg=f't = {t}')
    with pytest.raises(ValueError, match='finite'):
        trajectory.sample(float('nan'))
