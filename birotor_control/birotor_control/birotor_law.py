"""
The emergency (birotor) controller of Lippiello, Ruggiero, Serra (2014), Sec. III.

Everything is in the paper's frames (world z down, body FRD; see frames.py). After the loss
of one propeller the opposite motor is switched off too; the remaining pair gives the thrust u
and one torque, the yaw torque being slaved to the thrust (5). Equations as used here (each
derived, see the notes next to the code; the tests check every one):

* Translational model (2a): m p_ddot = m g e3 - u R e3. (1a) prints "+ R f" with f = [0 0 u];
  in the z-down frame the thrust points along -z_body, i.e. f = [0 0 -u], which is (2a).
* Virtual input (6): a = g e3 - (u/m) R(phi, theta_d, psi) e3. In the heading frame
  b = Rz(psi)^T (a - g e3) = -(u/m) [c_phi s_theta, -s_phi, c_phi c_theta].
* Altitude (8) with the integral the paper adds in Sec. IV:
  a_z = z_d_ddot + k_dz e_z_dot + k_pz e_z + k_iz int(e_z).
* Planar backstepping (Theorem 1) on e_dot = -G v, v_dot = alpha (11), G = [c_psi, s_psi]:
  xi = k_v G^T e (14), alpha = xi_dot + G^T e - k_b (v - xi) (the corrected (13)), with
  v = -G^T e_dot and xi_dot ~= k_v G^T e_dot (the psi_dot G_dot^T e term neglected), i.e.
  alpha = G^T [(k_v + k_b) e_dot + (1 + k_v k_b) e], which is (16).
* Tracking (the paper designs for regulation and runs tracking): e = p_d - p, e_dot = v_d - v,
  v = -G^T e_dot is the heading component of the velocity *relative to the reference*, and the
  reference acceleration is fed forward: a_xy = a_d,xy + G_dot v + G alpha (10).
* Thrust and desired angle (7): theta_d = atan2(-b1, -b3) (7b with the whole numerator
  b1 = a_x c_psi + a_y s_psi over a_z - g, the quadrant fixed by u > 0); thrust roll-aware,
  u = m sqrt(b1^2 + b3^2) / c_phi (delivers b1 and b3 exactly with the measured roll), or the
  paper's (7a) u = m |a - g e3| (selectable: BirotorGains.roll_aware_thrust).
* Angle loop: the controlled angle's acceleration, from
  eta_ddot = Q^-1 (I^-1 (tau - w x I w) - Q_dot eta_dot) (equivalent to (2b)), is affine in the
  one actuated torque, A tau_k + B; tau_k = (tau_bar - B) / A. For the pitch A = c_phi / I_y,
  whose inverse I_y / c_phi = I_y c_phi + I_y s_phi^2 / c_phi is (17)'s coefficient; the
  printed L1/L2 are not used. Then theta_ddot = tau_bar exactly on (2b) (18).
* PID (19) on the error: tau_bar = theta_d_ddot + k_d e_theta_dot + k_p e_theta
  + k_i int(e_theta). (19) prints k_d theta_dot, which is negative damping.
* theta_d, theta_d_dot, theta_d_ddot from the second-order filter (filters.py, Sec. III-D),
  initialised at the first desired angle.
* Rotor speeds from (4a), (4c) (allocation.py), w^2 clamped to [0, w_max^2].
* Failure of motor 1 or 3 (Remark 1; its mu is the virtual acceleration a): 1 and 3 off, the
  ROLL is controlled, tau_phi = l rho (w2^2 - w4^2), tau_psi = -c (w2^2 + w4^2) (the body
  spins the other way). b2 = (u/m) s_phi is the controllable planar component, along the
  body y axis, world direction G = [-s_psi, c_psi]: the backstepping runs with that G;
  phi_d = atan2(b2, -b3 / c_theta), u = m sqrt(b2^2 + (b3 / c_theta)^2).
"""

from dataclasses import dataclass
import enum
import math

import numpy as np

from birotor_control.allocation import (
    PITCH_PAIR,
    ROLL_PAIR,
    birotor_squared_speeds,
    clamp_squared_speeds,
)
from birotor_control.filters import SecondOrderFilter
from birotor_control.frames import (
    PaperReference,
    PaperState,
    cross3,
    euler_rate_matrix_inverse,
)
from birotor_control.params import BirotorGains, ModelParams

# The law needs cos(phi), cos(theta) away from 0 (the paper's configuration space Q);
# beyond ~87 deg it refuses the state (the node falls back).
MIN_COS_CONFIGURATION = 0.05


class ControlledAxis(enum.Enum):
    """Which body angle the birotor controls."""

    PITCH = 'pitch'  # motor 2 or 4 failed: 2 and 4 off (the paper's main case)
    ROLL = 'roll'    # motor 1 or 3 failed: 1 and 3 off (Remark 1)

    def __str__(self) -> str:
        return self.value


def axis_for_failed_motor(failed_motor: int) -> ControlledAxis:
    """2 or 4 -> PITCH, 1 or 3 -> ROLL; ValueError otherwise."""
    if isinstance(failed_motor, bool) or failed_motor not in (1, 2, 3, 4):
        raise ValueError(f'failed_motor must be one of 1, 2, 3, 4, got {failed_motor!r}')
    return ControlledAxis.PITCH if failed_motor in (2, 4) else ControlledAxis.ROLL


def motors_off_for_axis(axis: ControlledAxis) -> tuple[int, int]:
    """The switched-off pair (1-based)."""
    return (2, 4) if axis is ControlledAxis.PITCH else (1, 3)


@dataclass(frozen=True)
class BirotorOutput:
    """
    One step of the birotor law.

    rotor_speeds_rad_s: commanded speeds of motors 1..4 (off motors exactly 0).
    thrust_n: commanded u (before clamping). tau_controlled_n_m: tau_theta (PITCH) or
    tau_phi (ROLL), FRD, before clamping. desired_angle_rad: the filtered theta_d (or phi_d).
    angle_error_rad, angle_rate_error_rad_s: e_theta, e_theta_dot. alpha_mps2: (16).
    lyapunov_derivative: -W = -k_v (e^T G)^2 (the paper's Fig. 4(h)).
    position_error_m: p_d - p in the paper world. saturated: per motor, True when w^2 was
    clamped. motors_off: the switched-off motors (1-based).
    desired_angle_rate_rad_s, desired_angle_accel_rad_s2: the filter's derivatives of the
    desired angle (the feedforward of (19)).
    """

    rotor_speeds_rad_s: np.ndarray
    thrust_n: float
    tau_controlled_n_m: float
    controlled_axis: ControlledAxis
    desired_angle_rad: float
    desired_angle_rate_rad_s: float
    desired_angle_accel_rad_s2: float
    angle_error_rad: float
    angle_rate_error_rad_s: float
    alpha_mps2: float
    lyapunov_derivative: float
    position_error_m: np.ndarray
    saturated: tuple[bool, bool, bool, bool]
    motors_off: tuple[int, int]


def planar_direction(axis: ControlledAxis, psi: float, psi_dot: float
                     ) -> tuple[np.ndarray, np.ndarray]:
    """
    The controllable planar direction G and its time derivative (paper world, 2-vectors).

    PITCH: G = [c_psi, s_psi] (9) (body x axis projected); ROLL: G = [-s_psi, c_psi] (body y
    axis projected, the direction of b2).
    """
    c, s = math.cos(psi), math.sin(psi)
    if axis is ControlledAxis.PITCH:
        return np.array([c, s]), psi_dot * np.array([-s, c])
    return np.array([-s, c]), psi_dot * np.array([-c, -s])


@dataclass(frozen=True)
class PlanarLaw:
    """Outputs of the planar backstepping: v, xi, alpha (16), W, the composite z = v - xi."""

    v: float
    xi: float
    alpha: float
    W: float
    z: float


def planar_backstepping(e_xy: np.ndarray, e_dot_xy: np.ndarray, G: np.ndarray,
                        G_dot: np.ndarray, k_v: float, k_b: float,
                        exact_xi_derivative: bool = False) -> PlanarLaw:
    """
    Backstepping for e_dot = -G v, v_dot = alpha (11), Lyapunov V = |e|^2 / 2.

    Derivation. With v = xi = k_v G^T e (14): V_dot = -e^T G xi = -k_v (G^T e)^2 = -W <= 0.
    With z = v - xi and V_c = V + z^2 / 2:
    V_c_dot = -e^T G (xi + z) + z (alpha - xi_dot) = -W + z (alpha - xi_dot - G^T e), so
    alpha = xi_dot + G^T e - k_b z gives V_c_dot = -W - k_b z^2. The printed (13) has
    "- dV/de G" (+G where (11a) has -G): it would give alpha = xi_dot - G^T e - k_b z and
    V_c_dot = -W - k_b z^2 - 2 z G^T e, and it does not reduce to (16).
    xi_dot = k_v (G^T e_dot + G_dot^T e); (16) neglects the psi_dot term k_v G_dot^T e.
    v = -G^T e_dot (from (11a), the velocity measured). Then
    alpha = G^T [(k_v + k_b) e_dot + (1 + k_v k_b) e] (+ k_v G_dot^T e if exact), i.e. (16).
    """
    Ge = float(G @ e_xy)
    Ge_dot = float(G @ e_dot_xy)
    v = -Ge_dot
    xi = k_v * Ge
    xi_dot = k_v * Ge_dot
    if exact_xi_derivative:
        xi_dot += k_v * float(G_dot @ e_xy)
    z = v - xi
    alpha = xi_dot + Ge - k_b * z
    return PlanarLaw(v=v, xi=xi, alpha=alpha, W=k_v * Ge * Ge, z=z)


def thrust_and_angle(axis: ControlledAxis, a: np.ndarray, phi: float, theta: float, psi: float,
                     mass_kg: float, gravity_mps2: float, max_tilt_rad: float,
                     min_vertical_accel_mps2: float, roll_aware: bool = True
                     ) -> tuple[float, float]:
    """
    Invert (6): the virtual acceleration a (paper world) -> (u [N], desired angle [rad]).

    b = Rz(psi)^T (a - g e3) = -(u/m) [c_phi s_theta, -s_phi, c_phi c_theta].
    b3 = a_z - g is clamped to <= -min_vertical_accel (thrust only along -z_body).
    PITCH (phi measured): theta_d = atan2(-b1, -b3), clamped to +-max_tilt (then b1 is
    re-derived as b3 tan(theta_d)); u = m sqrt(b1^2 + b3^2) / c_phi (roll-aware: gives b1, b3
    exactly) or m sqrt(b1^2 + b2^2 + b3^2) ((7a)).
    ROLL (theta measured): b2 = (u/m) s_phi, b3 / c_theta = -(u/m) c_phi:
    phi_d = atan2(b2, -b3 / c_theta); u = m sqrt(b2^2 + (b3 / c_theta)^2) (roll-aware, here:
    "pitch-aware") or (7a).
    """
    c_psi, s_psi = math.cos(psi), math.sin(psi)
    b1 = c_psi * a[0] + s_psi * a[1]
    b2 = -s_psi * a[0] + c_psi * a[1]
    b3 = min(a[2] - gravity_mps2, -min_vertical_accel_mps2)
    if axis is ControlledAxis.PITCH:
        angle = math.atan2(-b1, -b3)
        if abs(angle) > max_tilt_rad:
            angle = math.copysign(max_tilt_rad, angle)
            b1 = b3 * math.tan(angle)
        if roll_aware:
            u = mass_kg * math.hypot(b1, b3) / math.cos(phi)
        else:
            u = mass_kg * math.sqrt(b1 * b1 + b2 * b2 + b3 * b3)
    else:
        b3c = b3 / math.cos(theta)
        angle = math.atan2(b2, -b3c)
        if abs(angle) > max_tilt_rad:
            angle = math.copysign(max_tilt_rad, angle)
            b2 = -b3c * math.tan(angle)
        if roll_aware:
            u = mass_kg * math.hypot(b2, b3c)
        else:
            u = mass_kg * math.sqrt(b1 * b1 + b2 * b2 + b3 * b3)
    return u, angle


def euler_rate_matrix_derivative(eta: np.ndarray, eta_dot: np.ndarray) -> np.ndarray:
    """Q_dot(eta, eta_dot), the time derivative of the paper's Q(eta)."""
    phi, theta = float(eta[0]), float(eta[1])
    phi_d, theta_d = float(eta_dot[0]), float(eta_dot[1])
    c_phi, s_phi = math.cos(phi), math.sin(phi)
    c_th, s_th = math.cos(theta), math.sin(theta)
    return np.array([
        [0.0, 0.0, -c_th * theta_d],
        [0.0, -s_phi * phi_d, -s_th * s_phi * theta_d + c_th * c_phi * phi_d],
        [0.0, -c_phi * phi_d, -s_th * c_phi * theta_d - c_th * s_phi * phi_d],
    ])


def angle_acceleration_affine(axis: ControlledAxis, inertia: tuple[float, float, float],
                              eta: np.ndarray, eta_dot: np.ndarray, omega_body: np.ndarray,
                              tau_psi: float) -> tuple[float, float]:
    """
    (A, B) with controlled-angle acceleration = A tau_k + B on the design model (2b).

    (2b) is M eta_ddot + C eta_dot = Q^T tau with M = Q^T I Q, C = Q^T S(w) I Q + Q^T I Q_dot,
    i.e. Q^T (I w_dot + w x I w - tau) = 0 with w = Q eta_dot: so
    eta_ddot = Q^-1 (I^-1 (tau - w x I w) - Q_dot eta_dot). tau = tau_k e_k + tau_psi e3
    (tau of the off axis is 0: (4b) or its roll analogue), hence A = (Q^-1)_kk / I_k
    (PITCH: c_phi / I_y; ROLL: 1 / I_x) and B = (Q^-1)_k . (I^-1 (tau_psi e3 - w x I w)
    - Q_dot eta_dot).
    """
    k = 1 if axis is ControlledAxis.PITCH else 0
    inertia_v = np.asarray(inertia, dtype=float)
    Q_inv = euler_rate_matrix_inverse(eta)
    w = np.asarray(omega_body, dtype=float)
    torque = np.array([0.0, 0.0, tau_psi]) - cross3(w, inertia_v * w)
    rhs = torque / inertia_v - euler_rate_matrix_derivative(eta, eta_dot) @ np.asarray(eta_dot,
                                                                                     float)
    return float(Q_inv[k, k] / inertia_v[k]), float(Q_inv[k] @ rhs)


class BirotorPair:
    """What every emergency law knows of its failure: the failed motor, the pair switched
    off with it and the angle left to control (shared by the paper's law and the
    momentum-aware one)."""

    def __init__(self, failed_motor: int) -> None:
        self._axis = axis_for_failed_motor(failed_motor)
        self._failed_motor = failed_motor
        self._motors_off = motors_off_for_axis(self._axis)

    @property
    def controlled_axis(self) -> ControlledAxis:
        """PITCH or ROLL."""
        return self._axis

    @property
    def motors_off(self) -> tuple[int, int]:
        """The switched-off motors (1-based)."""
        return self._motors_off

    @property
    def failed_motor(self) -> int:
        """The failed motor (1-based)."""
        return self._failed_motor


class BirotorController(BirotorPair):
    """
    The birotor emergency-landing law (paper Sec. III), one instance per failure.

    failed_motor: 1..4. 2 or 4 -> 2 and 4 off, pitch controlled; 1 or 3 -> 1 and 3 off, roll
    controlled. update() is called every gains.control_period_s with the measured state and
    the reference (paper frames). It can start from any state in the configuration space
    (tilted, with body rates, not spinning): the filter starts at the first desired angle and
    the integrators at zero.
    """

    def __init__(self, model: ModelParams, gains: BirotorGains, failed_motor: int) -> None:
        super().__init__(failed_motor)
        self._model = model
        self._gains = gains
        self._pair = PITCH_PAIR if self._axis is ControlledAxis.PITCH else ROLL_PAIR
        # tau_psi = c u / rho (5) for the 1-3 pair; the 2-4 pair spins the other way.
        self._yaw_sign = 1.0 if self._axis is ControlledAxis.PITCH else -1.0
        self._filter = SecondOrderFilter(gains.filter_cutoff_rad_s, gains.filter_damping,
                                         gains.control_period_s)
        self._int_ez = 0.0
        self._int_eangle = 0.0

    def reset(self) -> None:
        """Zero the integrators and re-arm the desired-angle filter."""
        self._int_ez = 0.0
        self._int_eangle = 0.0
        self._filter.reset()

    def update(self, state: PaperState, reference: PaperReference) -> BirotorOutput:
        """One control step; ValueError on a non-finite state/reference or one outside Q."""
        if not state.is_finite():
            raise ValueError('birotor law: non-finite state')
        if not reference.is_finite():
            raise ValueError('birotor law: non-finite reference')
        m, g = self._model.mass_kg, self._model.gravity_mps2
        gains = self._gains
        dt = gains.control_period_s
        phi, theta, psi = (float(v) for v in state.eta)
        if math.cos(phi) < MIN_COS_CONFIGURATION or math.cos(theta) < MIN_COS_CONFIGURATION:
            raise ValueError(f'birotor law: attitude (phi={phi:.3f}, theta={theta:.3f}) '
                             'outside the configuration space Q')
        e = reference.p_d - state.p
        e_dot = reference.v_d - state.p_dot
        lim = gains.integral_limit

        # Altitude (8) with integral.
        self._int_ez = min(lim, max(-lim, self._int_ez + e[2] * dt))
        a_z = (reference.a_d[2] + gains.k_dz * e_dot[2] + gains.k_pz * e[2]
               + gains.k_iz * self._int_ez)

        # Planar backstepping (14), (16), tracking form of (10).
        psi_dot = float(state.eta_dot[2])
        G, G_dot = planar_direction(self._axis, psi, psi_dot)
        law = planar_backstepping(e[:2], e_dot[:2], G, G_dot, gains.k_v, gains.k_b,
                                  gains.exact_xi_derivative)
        a_xy = reference.a_d[:2] + G_dot * law.v + G * law.alpha
        a = np.array([a_xy[0], a_xy[1], a_z])

        # (7): thrust and desired angle, then the filter (Sec. III-D).
        u, angle_raw = thrust_and_angle(self._axis, a, phi, theta, psi, m, g,
                                        gains.max_tilt_rad, gains.min_vertical_accel_mps2,
                                        gains.roll_aware_thrust)
        angle_d, angle_d_dot, angle_d_ddot = self._filter.update(angle_raw)
        if self._gains.raw_angle_in_error:
            angle_d = angle_raw

        # PID (19) on the controlled angle, then (17) by feedback linearisation.
        k = 1 if self._axis is ControlledAxis.PITCH else 0
        e_angle = angle_d - float(state.eta[k])
        e_angle_dot = angle_d_dot - float(state.eta_dot[k])
        self._int_eangle = min(lim, max(-lim, self._int_eangle + e_angle * dt))
        tau_bar = (angle_d_ddot + gains.k_dtheta * e_angle_dot + gains.k_ptheta * e_angle
                   + gains.k_itheta * self._int_eangle)
        tau_psi = self._yaw_sign * self._model.drag_torque_coefficient * u \
            / self._model.thrust_coefficient
        A, B = angle_acceleration_affine(self._axis, self._model.inertia_kg_m2, state.eta,
                                         state.eta_dot, state.omega_body, tau_psi)
        tau_k = (tau_bar - B) / A

        # (4a), (4c) (or the roll analogue), clamped.
        squared = birotor_squared_speeds(self._model, self._pair, u, tau_k)
        speeds, saturated = clamp_squared_speeds(self._model, squared, self._motors_off)
        speeds.setflags(write=False)
        error = np.array(e)
        error.setflags(write=False)
        return BirotorOutput(
            rotor_speeds_rad_s=speeds, thrust_n=u, tau_controlled_n_m=tau_k,
            controlled_axis=self._axis, desired_angle_rad=angle_d,
            desired_angle_rate_rad_s=angle_d_dot, desired_angle_accel_rad_s2=angle_d_ddot,
            angle_error_rad=e_angle,
            angle_rate_error_rad_s=e_angle_dot, alpha_mps2=law.alpha,
            lyapunov_derivative=-law.W, position_error_m=error, saturated=saturated,
            motors_off=self._motors_off)
