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

from dataclasses import dataclass
import math

import numpy as np

from birotor_control.allocation import (
    clamp_squared_speeds,
    desaturated_quadrotor_squared_speeds,
    quadrotor_squared_speeds,
)
from birotor_control.frames import PaperReference, PaperState, cross3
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


def _vee(S: np.ndarray) -> np.ndarray:
    return np.array([S[2, 1], S[0, 2], S[1, 0]])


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
        self._int_ex = np.zeros(3)

    def reset(self) -> None:
        """Zero the position integrator."""
        self._int_ex = np.zeros(3)

    def update(self, state: PaperState, reference: PaperReference,
               yaw_ref_paper_rad: float) -> NominalOutput:
        """One step; ValueError on non-finite input."""
        if not state.is_finite() or not reference.is_finite() or not math.isfinite(
                yaw_ref_paper_rad):
            raise ValueError('nominal law: non-finite state, reference or yaw reference')
        m, g = self._model.mass_kg, self._model.gravity_mps2
        gains = self._gains
        e3 = np.array([0.0, 0.0, 1.0])
        e_x = state.p - reference.p_d
        e_v = state.p_dot - reference.v_d
        lim = gains.integral_limit_m_s
        self._int_ex = np.clip(self._int_ex + e_x * gains.control_period_s, -lim, lim)
        F = (-self._k_x * e_x - self._k_v * e_v - self._k_i * self._int_ex - m * g * e3
             + m * reference.a_d)
        norm_F = float(np.linalg.norm(F))
        b3_d = -F / norm_F if norm_F > 1e-9 else e3.copy()
        # Clamp the tilt of b3_d from the downward vertical e3.
        cos_max = math.cos(gains.max_tilt_rad)
        if b3_d[2] < cos_max:
            horizontal = np.array([b3_d[0], b3_d[1], 0.0])
            h = float(np.linalg.norm(horizontal))
            horizontal = horizontal / h if h > 1e-12 else np.array([1.0, 0.0, 0.0])
            b3_d = cos_max * e3 + math.sin(gains.max_tilt_rad) * horizontal
        R = state.R
        f = max(0.0, float(-F @ R[:, 2]))
        b1_c = np.array([math.cos(yaw_ref_paper_rad), math.sin(yaw_ref_paper_rad), 0.0])
        b2_d = cross3(b3_d, b1_c)
        b2_d /= np.linalg.norm(b2_d)
        b1_d = cross3(b2_d, b3_d)
        R_d = np.column_stack([b1_d, b2_d, b3_d])
        e_R = 0.5 * _vee(R_d.T @ R - R.T @ R_d)
        W = state.omega_body
        M = -self._K_R * e_R - self._K_W * W + cross3(W, self._J * W)
        # saturated: the rotors whose unprioritised command left the range
        _, saturated = clamp_squared_speeds(self._model,
                                            quadrotor_squared_speeds(self._model, f, M))
        speeds, _ = clamp_squared_speeds(
            self._model, desaturated_quadrotor_squared_speeds(self._model, f, M))
        speeds.flags.writeable = False
        M.flags.writeable = False
        return NominalOutput(rotor_speeds_rad_s=speeds, thrust_n=f, torque_n_m=M,
                             saturated=saturated)
