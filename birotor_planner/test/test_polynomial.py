"""Seventh-order segments: boundary conditions, closed-form peaks, conditioning, hold."""

import numpy as np
import pytest

from birotor_planner.polynomial import (
    END_CONDITION_INVERSE,
    REST_TO_REST_PEAK_ACCELERATION,
    REST_TO_REST_PEAK_JERK,
    REST_TO_REST_PEAK_SPEED,
    Polynomial7,
    PolynomialSegment,
    rest_to_rest_law,
)

DURATIONS_S = [0.5, 1.0, 7.3, 20.0, 100.0]
BC_TOL = 1e-9


def test_end_condition_inverse_is_exact():
    matrix = np.array([[1, 1, 1, 1], [4, 5, 6, 7], [12, 20, 30, 42], [24, 60, 120, 210]])
    np.testing.assert_allclose(END_CONDITION_INVERSE @ matrix, np.eye(4), atol=1e-13)


@pytest.mark.parametrize('duration_s', DURATIONS_S)
@pytest.mark.parametrize(
    'p0, p1',
    [((1.0, 1.0, 1.0), (0.0, 0.0, 0.0)), ((-3.0, 2.0, 10.0), (40.0, -25.0, 0.5)),
     ((0.2, 0.2, 0.2), (0.2, 0.2, 0.2))],
)
def test_rest_to_rest_boundary_conditions(p0, p1, duration_s):
    segment = PolynomialSegment.rest_to_rest(p0, p1, duration_s)
    start = segment.sample(0.0)
    end = segment.sample(duration_s)
    np.testing.assert_allclose(start.position, p0, atol=BC_TOL, rtol=0)
    np.testing.assert_allclose(end.position, p1, atol=BC_TOL, rtol=0)
    for point in (start, end):
        for derivative in (point.velocity, point.acceleration, point.jerk):
            np.testing.assert_allclose(derivative, 0.0, atol=BC_TOL)
    assert segment.duration_s == duration_s


@pytest.mark.parametrize('duration_s', DURATIONS_S)
def test_from_boundary_conditions(duration_s):
    rng = np.random.default_rng(7)
    p0, v0, a0, j0, p1, v1, a1, j1 = rng.uniform(-2.0, 2.0, size=(8, 3))
    segment = PolynomialSegment.from_boundary(p0, v0, a0, j0, p1, v1, a1, j1, duration_s)
    start = segment.sample(0.0)
    end = segment.sample(duration_s)
    for got, want in zip((start.position, start.velocity, start.acceleration, start.jerk,
                          end.position, end.velocity, end.acceleration, end.jerk),
                         (p0, v0, a0, j0, p1, v1, a1, j1), strict=True):
        np.testing.assert_allclose(got, want, atol=BC_TOL, rtol=0)


def test_from_boundary_none_means_zero_and_matches_rest_to_rest():
    general = PolynomialSegment.from_boundary(
        (1, 2, 3), None, None, None, (4, 5, 6), None, None, None, 3.0
    )
    rest = PolynomialSegment.rest_to_rest((1, 2, 3), (4, 5, 6), 3.0)
    np.testing.assert_allclose(general.polynomial.coefficients, rest.polynomial.coefficients,
                               atol=1e-12)


@pytest.mark.parametrize('duration_s', [0.5, 20.0, 100.0])
def test_rest_to_rest_closed_form_peaks(duration_s):
    delta = np.array([3.0, -4.0, 12.0])  # |delta| = 13 m
    segment = PolynomialSegment.rest_to_rest((0, 0, 0), delta, duration_s)
    samples = segment.sample_uniform(20001)
    distance = 13.0
    speed = np.linalg.norm(samples.velocity, axis=1).max()
    accel = np.linalg.norm(samples.acceleration, axis=1).max()
    jerk = np.linalg.norm(samples.jerk, axis=1).max()
    assert speed == pytest.approx(REST_TO_REST_PEAK_SPEED * distance / duration_s, rel=1e-9)
    assert accel == pytest.approx(
        REST_TO_REST_PEAK_ACCELERATION * distance / duration_s**2, rel=1e-6)
    assert jerk == pytest.approx(REST_TO_REST_PEAK_JERK * distance / duration_s**3, rel=1e-6)
    assert REST_TO_REST_PEAK_ACCELERATION == pytest.approx(7.5132, abs=1e-4)


@pytest.mark.parametrize('duration_s', [0.5, 4.0, 100.0])
def test_derivatives_match_finite_differences(duration_s):
    rng = np.random.default_rng(3)
    p0, v0, a0, j0, p1 = rng.uniform(-1.0, 1.0, size=(5, 3))
    segment = PolynomialSegment.from_boundary(p0, v0, a0, j0, p1, None, None, None,
                                              duration_s)
    h = 1e-5 * duration_s
    ts = np.linspace(0.1, 0.9, 7) * duration_s
    d = segment.derivatives_at(ts)
    for order in range(1, 5):
        numeric = (segment.derivatives_at(ts + h)[order - 1]
                   - segment.derivatives_at(ts - h)[order - 1]) / (2 * h)
        scale = np.abs(d[order]).max() + np.abs(d[order - 1]).max() / duration_s
        np.testing.assert_allclose(d[order], numeric, atol=1e-6 * scale, rtol=0)


def test_hold_before_and_after():
    segment = PolynomialSegment.from_boundary(
        (1, 1, 1), (0.5, 0, -0.2), (0.1, 0, 0), None, (0, 0, 0), None, None, None, 5.0
    )
    for t, position in ((-3.0, (1, 1, 1)), (5.0 + 1e-6, (0, 0, 0)), (1e6, (0, 0, 0))):
        point = segment.sample(t)
        np.testing.assert_allclose(point.position, position, atol=BC_TOL)
        for derivative in (point.velocity, point.acceleration, point.jerk, point.snap):
            np.testing.assert_array_equal(derivative, 0.0)


def test_sample_many_matches_sample():
    segment = PolynomialSegment.rest_to_rest((1, 2, 3), (0, 0, 0), 4.0)
    ts = np.array([-1.0, 0.0, 0.3, 2.0, 3.99, 4.0, 9.0])
    many = segment.sample_many(ts)
    assert len(many) == ts.size
    for i, t in enumerate(ts):
        one = segment.sample(t)
        np.testing.assert_array_equal(many.point(i).position, one.position)
        np.testing.assert_array_equal(many.acceleration[i], one.acceleration)


@pytest.mark.parametrize(
    'p0, p1, duration_s',
    [((np.nan, 0, 0), (0, 0, 0), 1.0), ((0, 0, 0), (0, np.inf, 0), 1.0),
     ((0, 0, 0), (1, 0, 0), 0.0), ((0, 0, 0), (1, 0, 0), -1.0),
     ((0, 0, 0), (1, 0, 0), np.nan), ((0, 0), (1, 0, 0), 1.0)],
)
def test_invalid_input_rejected(p0, p1, duration_s):
    with pytest.raises(ValueError):
        PolynomialSegment.rest_to_rest(p0, p1, duration_s)


def test_nan_velocity_and_time_rejected():
    with pytest.raises(ValueError, match='v0'):
        PolynomialSegment.from_boundary((0, 0, 0), (np.nan, 0, 0), None, None, (1, 0, 0),
                                        None, None, None, 2.0)
    segment = PolynomialSegment.rest_to_rest((0, 0, 0), (1, 0, 0), 2.0)
    with pytest.raises(ValueError):
        segment.sample(np.nan)


def test_scalar_law():
    law = rest_to_rest_law(2.5, 10.0)
    values = law.evaluate([0.0, 5.0, 10.0])[:, :, 0]
    np.testing.assert_allclose(values[0], [0.0, 1.25, 2.5], atol=1e-12)
    assert values[1, 1] == pytest.approx(REST_TO_REST_PEAK_SPEED * 2.5 / 10.0, rel=1e-12)
    assert isinstance(law, Polynomial7) and law.dimension == 1


def _horner_per_order(polynomial: Polynomial7, times_s: np.ndarray) -> np.ndarray:
    """The evaluation before the one-pass table: a Horner pass per derivative order."""
    coeffs = polynomial.coefficients
    derivatives = [coeffs]
    for _ in range(1, 5):
        previous = derivatives[-1]
        derivatives.append(previous[1:] * np.arange(1, previous.shape[0], dtype=float)[:, None])
    tau = times_s / polynomial.duration_s
    out = np.empty((5, tau.shape[0], coeffs.shape[1]))
    for order, table in enumerate(derivatives):
        value = np.broadcast_to(table[-1], out.shape[1:]).copy()
        for coefficient in table[-2::-1]:
            value *= tau[:, None]
            value += coefficient
        out[order] = value / polynomial.duration_s**order
    return out


@pytest.mark.parametrize('count', [1, 50])
def test_one_pass_evaluation_is_horner_bit_for_bit(count):
    rng = np.random.default_rng(3)
    for _ in range(200):
        polynomial = Polynomial7(rng.normal(size=(8, 3)) * 10, rng.uniform(0.1, 30.0))
        times = rng.uniform(0.0, polynomial.duration_s, count)
        np.testing.assert_array_equal(polynomial.evaluate(times),
                                      _horner_per_order(polynomial, times))
