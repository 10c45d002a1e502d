"""filters.py: the desired-angle low-pass with derivatives (paper Sec. III-D)."""

import math

import numpy as np
import pytest
from scipy.signal import StateSpace, lsim

from birotor_control.filters import SecondOrderFilter


def test_first_sample_does_not_kick():
    f = SecondOrderFilter(40.0, 0.7, 0.01)
    assert f.update(0.3) == (0.3, 0.0, 0.0)
    f.reset()
    assert not f.initialised
    assert f.update(-0.2) == (-0.2, 0.0, 0.0)


def test_matches_the_continuous_filter_with_zoh_input():
    wc, zeta, dt = 40.0, 0.7, 0.01
    t = np.arange(0.0, 2.0, dt)
    r = 0.1 * np.sin(3.0 * t) + 0.05 * (t > 0.5)
    f = SecondOrderFilter(wc, zeta, dt)
    f.update(0.0)
    f.reset()
    # Start from rest at r = 0 like the continuous reference below.
    f.update(0.0)
    ys = [f.update(x) for x in r[1:]]
    system = StateSpace([[0, 1], [-wc**2, -2 * zeta * wc]], [[0], [wc**2]], np.eye(2),
                        np.zeros((2, 1)))
    t_fine = np.arange(0.0, t[-1], dt / 50)
    r_fine = r[np.minimum((t_fine / dt + 1e-9).astype(int), len(r) - 1)]
    _, _, x = lsim(system, r_fine, t_fine, interp=False)
    idx = np.searchsorted(t_fine, t[1:-1] - 1e-12)
    y = np.array([v[0] for v in ys])[:-1]
    y_dot = np.array([v[1] for v in ys])[:-1]
    np.testing.assert_allclose(y, x[idx, 0], atol=2e-4)
    np.testing.assert_allclose(y_dot, x[idx, 1], atol=5e-3)


def test_derivatives_of_a_sine():
    # In steady state y, y_dot are the sine through H(jw) = wc^2 / (wc^2 - w^2 + 2j zeta wc w)
    # (plus the half-sample delay of the zero-order hold) and its derivative; y_ddot is the
    # value just after the input step (right limit): with the left limit (previous input) its
    # mean is the smooth second derivative, and their difference is the step wc^2 dr.
    wc, zeta, dt, w = 40.0, 0.7, 0.01, 7.0
    f = SecondOrderFilter(wc, zeta, dt)
    H = wc**2 / (wc**2 - w**2 + 2j * zeta * wc * w)
    r = [math.sin(w * k * dt) for k in range(400)]
    out = [f.update(x) for x in r]
    for k in (300, 333, 371):
        phase = w * k * dt + np.angle(H) - w * dt / 2
        y, y_dot, y_ddot = out[k]
        assert y == pytest.approx(abs(H) * math.sin(phase), abs=2e-3)
        assert y_dot == pytest.approx(abs(H) * w * math.cos(phase), abs=0.03 * w)
        assert y_ddot == pytest.approx(wc**2 * (r[k] - y) - 2 * zeta * wc * y_dot)
        left = wc**2 * (r[k - 1] - y) - 2 * zeta * wc * y_dot
        smooth = -abs(H) * w * w * math.sin(phase)
        assert 0.5 * (y_ddot + left) == pytest.approx(smooth, abs=0.08 * w * w)


def test_rejects_bad_settings():
    with pytest.raises(ValueError):
        SecondOrderFilter(0.0, 0.7, 0.01)
    with pytest.raises(ValueError):
        SecondOrderFilter(400.0, 0.7, 0.01)
