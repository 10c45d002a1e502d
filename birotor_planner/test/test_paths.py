"""Paths with a seventh-order arclength law: on-path, speed = ds/dt, semicircle geometry."""

import numpy as np
import pytest

from birotor_planner.paths import (
    ArclengthTrajectory,
    ArcPath,
    LinePath,
    default_bulge_direction,
    semicircle_through,
)
from birotor_planner.polynomial import REST_TO_REST_PEAK_SPEED

SQRT2 = np.sqrt(2.0)
PATHS = {
    'line': LinePath((1.0, -2.0, 3.0), (-4.0, 0.5, 0.0)),
    'arc': ArcPath((0.5, 0.5, 0.5), 0.5, (0, 0, 1), (1 / SQRT2, 1 / SQRT2, 0), np.pi),
    'tilted_arc': ArcPath((1, 2, 3), 2.5, (1, 0, 0), (0, 0.6, 0.8), 1.5 * np.pi),
}


def distance_to_path(path, points):
    if isinstance(path, LinePath):
        return path.distance_to(points)
    return path.distance_to_circle(points)


@pytest.mark.parametrize('name', sorted(PATHS))
@pytest.mark.parametrize('duration_s', [0.5, 20.0, 100.0])
def test_speed_equals_ds_dt_and_stays_on_path(name, duration_s):
    path = PATHS[name]
    trajectory = ArclengthTrajectory(path, duration_s)
    ts = np.linspace(0.0, duration_s, 1001)
    samples = trajectory.sample_many(ts)
    s, s_dot = trajectory.arclength(ts)[:2]
    np.testing.assert_allclose(np.linalg.norm(samples.velocity, axis=1), np.abs(s_dot),
                               atol=1e-12, rtol=1e-9)
    assert distance_to_path(path, samples.position).max() < 1e-9
    np.testing.assert_allclose(samples.position, path.derivatives(s)[0], atol=1e-12)
    peak = np.linalg.norm(samples.velocity, axis=1).max()
    assert peak == pytest.approx(REST_TO_REST_PEAK_SPEED * path.length_m / duration_s, rel=1e-9)


@pytest.mark.parametrize('name', sorted(PATHS))
def test_rest_at_both_ends(name):
    path = PATHS[name]
    trajectory = ArclengthTrajectory(path, 6.0)
    for t, position in ((0.0, path.start), (6.0, path.end)):
        point = trajectory.sample(t)
        np.testing.assert_allclose(point.position, position, atol=1e-12)
        for derivative in (point.velocity, point.acceleration, point.jerk):
            np.testing.assert_allclose(derivative, 0.0, atol=1e-12)


@pytest.mark.parametrize('name', sorted(PATHS))
def test_chain_rule_matches_finite_differences(name):
    trajectory = ArclengthTrajectory(PATHS[name], 3.0)
    ts = np.linspace(0.2, 2.8, 9)
    h = 1e-5
    d = trajectory.derivatives_at(ts)
    for order in range(1, 5):
        numeric = (trajectory.derivatives_at(ts + h)[order - 1]
                   - trajectory.derivatives_at(ts - h)[order - 1]) / (2 * h)
        np.testing.assert_allclose(d[order], numeric, atol=1e-5 * np.abs(d[order]).max())


def test_arc_centripetal_acceleration_at_mid():
    arc = PATHS['arc']
    trajectory = ArclengthTrajectory(arc, 10.0)
    mid = trajectory.sample(5.0)  # s_ddot = 0 at t = T/2: pure centripetal, |a| = v^2 / r
    speed = np.linalg.norm(mid.velocity)
    np.testing.assert_allclose(mid.acceleration, -(speed**2 / arc.radius_m)
                               * (mid.position - arc.centre) / arc.radius_m, atol=1e-12)


def test_case_c_semicircle_geometry():
    p1, p2, p3 = (0.5, 0.5, 1.0), (0.5, 0.5, 0.5), (0.5, 0.5, 0.0)
    arc = semicircle_through(p1, p2, p3)
    assert arc.radius_m == pytest.approx(0.5)
    assert arc.length_m == pytest.approx(0.5 * np.pi)
    np.testing.assert_allclose(arc.centre, p2)
    np.testing.assert_allclose(arc.start, p1, atol=1e-12)
    np.testing.assert_allclose(arc.end, p3, atol=1e-12)
    np.testing.assert_allclose(arc.sweep_direction, (1 / SQRT2, 1 / SQRT2, 0.0), atol=1e-15)
    # Apex: away from the landing point (origin), at the obstacle's height.
    np.testing.assert_allclose(arc.point(arc.length_m / 2),
                               (0.5 + 0.5 / SQRT2, 0.5 + 0.5 / SQRT2, 0.5), atol=1e-12)
    points = arc.derivatives(np.linspace(0, arc.length_m, 501))[0]
    np.testing.assert_allclose(np.linalg.norm(points - np.array(p2), axis=1), 0.5, atol=1e-12)


@pytest.mark.parametrize('bulge', [(1, 0, 0), (0, -1, 0), (-1, -1, 0)])
def test_semicircle_bulge_parameter(bulge):
    arc = semicircle_through((0, 0, 2), (0, 0, 1), (0, 0, 0), bulge_direction=bulge)
    expected = np.array(bulge, dtype=float) / np.linalg.norm(bulge)
    np.testing.assert_allclose(arc.point(arc.length_m / 2), np.array((0, 0, 1)) + expected,
                               atol=1e-12)


def test_default_bulge_fallbacks_are_perpendicular():
    # Obstacle straight above the landing point: fall back to (1, 1, 0) / sqrt 2.
    np.testing.assert_allclose(default_bulge_direction((0, 0, 2), (0, 0, 1)),
                               (1 / SQRT2, 1 / SQRT2, 0), atol=1e-15)
    # Horizontal diameter along (1, 1, 0): away-vector parallel to it, fall back to x -> made
    # perpendicular, still horizontal.
    w = default_bulge_direction((2, 2, 1), (1, 1, 1))
    assert abs(w @ np.array([1, 1, 0])) < 1e-12 and abs(w[2]) < 1e-12
    assert np.linalg.norm(w) == pytest.approx(1.0)


def test_semicircle_rejects_bad_input():
    with pytest.raises(ValueError, match='midpoint'):
        semicircle_through((0, 0, 2), (0.1, 0, 1), (0, 0, 0))
    with pytest.raises(ValueError, match='perpendicular'):
        semicircle_through((0, 0, 2), (0, 0, 1), (0, 0, 0), bulge_direction=(1, 0, 1))
    with pytest.raises(ValueError, match='differ'):
        semicircle_through((0, 0, 1), (0, 0, 1), (0, 0, 1))
    with pytest.raises(ValueError):
        semicircle_through((0, 0, np.nan), (0, 0, 1), (0, 0, 0))


def test_arc_constructor_validation():
    with pytest.raises(ValueError, match='perpendicular'):
        ArcPath((0, 0, 0), 1.0, (1, 0, 0), (1 / SQRT2, 1 / SQRT2, 0), np.pi)
    with pytest.raises(ValueError, match='unit'):
        ArcPath((0, 0, 0), 1.0, (2, 0, 0), (0, 1, 0), np.pi)
    with pytest.raises(ValueError, match='radius'):
        ArcPath((0, 0, 0), 0.0, (1, 0, 0), (0, 1, 0), np.pi)
    with pytest.raises(ValueError, match='sweep'):
        ArcPath((0, 0, 0), 1.0, (1, 0, 0), (0, 1, 0), 7.0)


def test_zero_length_line_is_stationary():
    trajectory = ArclengthTrajectory(LinePath((1, 2, 3), (1, 2, 3)), 2.0)
    samples = trajectory.sample_uniform(11)
    np.testing.assert_allclose(samples.position, np.tile((1, 2, 3), (11, 1)))
    np.testing.assert_array_equal(samples.velocity, 0.0)
