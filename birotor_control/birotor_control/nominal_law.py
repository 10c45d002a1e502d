"""
Nominal four-rotor position controller: geometric tracking on SO(3) (Lee, Leok, McClamroch,
"Geometric tracking control of a quadrotor UAV on SE(3)", CDC 2010).

Lee et al. use the paper's frames already (world z down, body FRD, m p_ddot = m g e3 - f R e3),
so the law is written as in their paper:

    F = -k_x e_x - k_v e_v - k_i int(e_x) - m g e3 + m a_d      (e_x = p - p_d, e_v = v - v_d)
    b3_d = -F / |F| (tilt from e3 clamped to max_tilt), f = -F . R e3,
    b1_c = [c_psi_d, s_psi_d, 0], b2_d = b3_d x b1_c / |.|, b1_d = b2_d x b3_d,
    e_R = vee(R_d^T R - R^T R_d) / 2, e_W = W (the desired body rate is taken as 0),
    M = -K_R e_R - K_W e_W + W x J W,

then (3) inverted (allocation.py) with roll/pitch before yaw before thrust when a rotor
saturates (desaturated_quadrotor_squared_speeds, after PX4's sequential desaturation), and
clamped at the rotor limit. The roll/pitch gains are as stiff as the rotors allow, capped for
the motor lag (NominalGains.lag_limited_gains). Setting Omega_d = 0 is exact
for a setpoint and a small lag on slow trajectories (left out: Omega_d from the jerk).
"""

from collections.abc import Sequence
from dataclasses import dataclass
import math

import numpy as np

from birotor_control.allocation import (
    clamp_squared_speeds,
    desaturated_squared_speed_tuple,
    quadrotor_squared_speed_tuple,
)
from birotor_control.frames import PaperReference, PaperState, cross3_floats
from birotor_control.params import ModelParams, NominalGains


@dataclass(frozen=True)
class NominalOutput:
    """
    One step of the nominal law.

    rotor_speeds_rad_s: motors 1..4 [rad/s]; thrust_n: f [N] (before clamping);
    torque_n_m: M in body FRD (tau_phi, tau_theta, tau_psi) [N m]; saturated: per motor.
    """

    rotor_speeds_rad_s: np.ndarray
    thrust_n: float
    torque_n_m: np.ndarray
    saturated: tuple[bool, bool, bool, bool]


class NominalController:
    """Lee et al. (2010) geometric controller with a clamped position integrator."""

    def __init__(self, model: ModelParams, gains: NominalGains) -> None:
        self._model = model
        self._gains = gains
        m = model.mass_kg
        self._k_x = m * gains.position_gain
        self._k_v = m * gains.velocity_gain
        self._k_i = m * gains.position_integral_gain
        J = np.asarray(model.inertia_kg_m2)
        self._J = J
        attitude_gain, angular_rate_gain = gains.lag_limited_gains()
        self._K_R = J * np.asarray(attitude_gain)
        self._K_W = J * np.asarray(angular_rate_gain)
        self._J_floats = tuple(J.tolist())
        self._K_R_floats = tuple(self._K_R.tolist())
        self._K_W_floats = tuple(self._K_W.tolist())
        self._int_ex = [0.0, 0.0, 0.0]

    def reset(self) -> None:
        """Zero the position integrator."""
        self._int_ex = [0.0, 0.0, 0.0]

    def update(self, state: PaperState, reference: PaperReference,
               yaw_ref_paper_rad: float) -> NominalOutput:
        """One step; ValueError on non-finite input. In float arithmetic (it runs every
        period, where floats are several times cheaper than numpy on 3-vectors)."""
        if not state.is_finite() or not reference.is_finite() or not math.isfinite(
                yaw_ref_paper_rad):
            raise ValueError('nominal law: non-finite state, reference or yaw reference')
        m, g = self._model.mass_kg, self._model.gravity_mps2
        gains = self._gains
        p, p_d = state.p.tolist(), reference.p_d.tolist()
        v, v_d = state.p_dot.tolist(), reference.v_d.tolist()
        e_x = [p[i] - p_d[i] for i in range(3)]
        e_v = [v[i] - v_d[i] for i in range(3)]
        lim, period = gains.integral_limit_m_s, gains.control_period_s
        integral = self._int_ex
        self._int_ex = [min(max(integral[i] + e_x[i] * period, -lim), lim) for i in range(3)]
        a_d = reference.a_d.tolist()
        F = [-self._k_x * e_x[i] - self._k_v * e_v[i] - self._k_i * self._int_ex[i]
             - (m * g if i == 2 else 0.0) + m * a_d[i] for i in range(3)]  # e3 = (0, 0, 1)
        norm_F = math.sqrt(F[0] * F[0] + F[1] * F[1] + F[2] * F[2])
        b3 = (-F[0] / norm_F, -F[1] / norm_F, -F[2] / norm_F) if norm_F > 1e-9 else (
            0.0, 0.0, 1.0)
        # Clamp the tilt of b3_d from the downward vertical e3.
        cos_max = math.cos(gains.max_tilt_rad)
        if b3[2] < cos_max:
            h = math.hypot(b3[0], b3[1])
            hx, hy = (b3[0] / h, b3[1] / h) if h > 1e-12 else (1.0, 0.0)
            sin_max = math.sin(gains.max_tilt_rad)
            b3 = (sin_max * hx, sin_max * hy, cos_max)
        R = state.R.tolist()
        f = max(0.0, -(F[0] * R[0][2] + F[1] * R[1][2] + F[2] * R[2][2]))
        b1_c = (math.cos(yaw_ref_paper_rad), math.sin(yaw_ref_paper_rad), 0.0)
        b2 = cross3_floats(b3, b1_c)
        n2 = math.sqrt(b2[0] * b2[0] + b2[1] * b2[1] + b2[2] * b2[2])
        b2 = (b2[0] / n2, b2[1] / n2, b2[2] / n2)
        b1 = cross3_floats(b2, b3)
        # e_R = vee(R_d^T R - R^T R_d) / 2, R_d = [b1 b2 b3]: with A = R_d^T R,
        # A_ij = b_i . R e_j, and vee(A - A^T) = (A21 - A12, A02 - A20, A10 - A01)
        e_R = (0.5 * (_dot_column(b3, R, 1) - _dot_column(b2, R, 2)),
               0.5 * (_dot_column(b1, R, 2) - _dot_column(b3, R, 0)),
               0.5 * (_dot_column(b2, R, 0) - _dot_column(b1, R, 1)))
        W = state.omega_body.tolist()
        J = self._J_floats
        gyro = cross3_floats(W, (J[0] * W[0], J[1] * W[1], J[2] * W[2]))
        K_R, K_W = self._K_R_floats, self._K_W_floats
        M = [-K_R[i] * e_R[i] - K_W[i] * W[i] + gyro[i] for i in range(3)]
        # saturated: the rotors whose unprioritised command left the range
        _, saturated = clamp_squared_speeds(self._model,
                                            quadrotor_squared_speed_tuple(self._model, f, *M))
        speeds, _ = clamp_squared_speeds(
            self._model, desaturated_squared_speed_tuple(self._model, f, *M))
        M = np.array(M)
        speeds.setflags(write=False)
        M.setflags(write=False)
        return NominalOutput(rotor_speeds_rad_s=speeds, thrust_n=f, torque_n_m=M,
                             saturated=saturated)


def _dot_column(b: Sequence[float], R: list[list[float]], j: int) -> float:
    """b . R e_j (column j of R, as nested lists)."""
    return b[0] * R[0][j] + b[1] * R[1][j] + b[2] * R[2][j]
