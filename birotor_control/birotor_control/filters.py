"""
Second-order low-pass digital filter with derivatives (paper Sec. III-D).

The paper smooths the desired angle theta_d "with a second-order low-pass digital filter" and
takes its first and second derivatives from it, without giving the filter. Here it is the
continuous filter

    y_ddot = omega_c^2 (r - y) - 2 zeta omega_c y_dot,

discretised exactly for a zero-order-hold input (the matrix exponential of the 2x2 state
matrix), so it is stable and has the continuous filter's response at every sample time. At
each sample k the outputs are the state y, y_dot (a function of the inputs up to r_{k-1}) and

    y_ddot = omega_c^2 (r_k - y) - 2 zeta omega_c y_dot,

the filter's acceleration at the start of the period over which r_k (and the torque computed
from it) is held. The staircase input makes y_ddot jump by omega_c^2 (r_k - r_{k-1}) at each
sample, so this value leads the smooth second derivative (by ~omega_c^2 dt / 2 times the
input's rate): a phase lead that offsets part of the filter's and the zero-order hold's lag.
Chosen by closed-loop comparison on the paper's case A (max error 0.58 cm, against 1.5 cm
with the mean of the two one-sided values, which tracks the smooth second derivative, and
1.7 cm with the mean over the coming period). The state is then advanced over one period
with r_k held. The first sample initialises y = r_0, y_dot = 0 (so y_ddot = 0): a mode
switch does not kick the angle loop.
"""

import math

import numpy as np
from scipy.linalg import expm


class SecondOrderFilter:
    """Critically-or-under-damped second-order low-pass with derivative outputs."""

    def __init__(self, cutoff_rad_s: float, damping: float, period_s: float) -> None:
        if not (cutoff_rad_s > 0.0 and damping > 0.0 and period_s > 0.0):
            raise ValueError('cutoff_rad_s, damping and period_s must be > 0, got '
                             f'{cutoff_rad_s}, {damping}, {period_s}')
        if cutoff_rad_s * period_s > math.pi:
            raise ValueError(f'cutoff_rad_s must be below the Nyquist rate {math.pi / period_s}')
        self._w2 = cutoff_rad_s**2
        self._2zw = 2.0 * damping * cutoff_rad_s
        A = np.array([[0.0, 1.0], [-self._w2, -self._2zw]])
        B = np.array([0.0, self._w2])
        self._Ad = expm(A * period_s)
        # Bd = A^-1 (Ad - I) B (A is invertible: det = w^2 > 0).
        self._Bd = np.linalg.solve(A, (self._Ad - np.eye(2)) @ B)
        self._a = tuple(float(v) for v in self._Ad.ravel())
        self._b = tuple(float(v) for v in self._Bd)
        self._y = 0.0
        self._y_dot = 0.0
        self._initialised = False

    def reset(self) -> None:
        """Forget the state; the next update initialises at its input."""
        self._initialised = False
        self._y = 0.0
        self._y_dot = 0.0

    @property
    def initialised(self) -> bool:
        """True after the first update since construction or reset."""
        return self._initialised

    def update(self, r: float) -> tuple[float, float, float]:
        """Feed one sample; return (y, y_dot, y_ddot) at this sample time."""
        r = float(r)
        if not self._initialised:
            self._y, self._y_dot = r, 0.0
            self._initialised = True
        y, y_dot = self._y, self._y_dot
        y_ddot = self._w2 * (r - y) - self._2zw * y_dot
        a00, a01, a10, a11 = self._a
        b0, b1 = self._b
        self._y = a00 * y + a01 * y_dot + b0 * r
        self._y_dot = a10 * y + a11 * y_dot + b1 * r
        return y, y_dot, y_ddot
