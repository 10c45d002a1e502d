"""
A momentum-aware emergency law for the birotor: reduced-attitude LQR about the steady spin.

The paper's law (birotor_law.py, Lippiello, Ruggiero, Serra 2014) controls the pitch angle
only and leaves the roll to the gyroscopic stiffness of the spinning vehicle. That stiffness is
the TOTAL angular momentum about the body z axis, body plus rotors. With the rotor spin
directions that give (3d) (docs/conventions.md) the rotors' momentum nearly cancels the body's
(docs/birotor_stability.md), so here the attitude loop is designed on the full model (1) with
both momenta, after Mueller & D'Andrea (ICRA 2014, the paper's reference [23]): primary axis
n fixed in the body (here the thrust axis, body z), state = the two tilting body rates and the
body-frame components of the desired thrust direction, one actuated torque, LQR.

Frames are the paper's (world z down, body FRD; frames.py), like birotor_law.py.

Derivation (full model (1), consistent sign).

* (1b) in body FRD: I w_dot = tau - w x (I w) - w x (h e3) - F_o w, with the rotors' angular
  momentum relative to the body h e3 = I_p sum_i s_i w_i e3. A body reaction +c w_i^2 about
  z_FRD (3d) means rotor i spins about -z_FRD, so CONSISTENT: s = (-1, +1, -1, +1) (motors
  1..4) and -w x (h e3) = +g_a; PAPER ((1b) as printed, -g_a): s = (+1, +1, +1, +1).
* Equilibrium (hover, level): u = m g, the active pair at w_bar = sqrt(u / (2 rho)),
  controlled torque 0, yaw torque tau_psi = sigma c u / rho (5) (sigma = +1 with 2, 4 off,
  -1 with 1, 3 off: that pair spins the other way), spin rate r_bar = tau_psi / F_o,z (the
  yaw friction of (1b) balances it), h_bar = I_p (s_a + s_b) w_bar. Motors 2, 4 off:
  r_bar = +7.47 rad/s, h_bar = -0.0389 N m s (consistent) or +0.0389 (paper). Motors 1, 3
  off: r_bar = -7.47 rad/s, h_bar = +0.0389 on BOTH settings (the printed g_a happens to be
  right for rotors 2, 4), so a roll-controlled birotor always has the cancelling momenta.
* Linearised tilting rates about w = (0, 0, r_bar) (p, q small; h and r perturbations enter
  at second order because they multiply p or q):
      p_dot = -F_x / I_x p - W_x q + tau_phi / I_x,      W_x = ((I_z - I_y) r_bar + h_bar) / I_x
      q_dot =  W_y p - F_y / I_y q + tau_theta / I_y,    W_y = ((I_z - I_x) r_bar + h_bar) / I_y
  (W is the body-frame nutation rate; in the world it is W + r_bar = (I_z r_bar + h_bar) / I,
  the total momentum over the tilt inertia).
* Reduced attitude: z_d = desired body-z direction in the world (unit, from the outer loop),
  n = R^T z_d its body components; for z_d held constant n_dot = n x w; at n = e3
      nx_dot = r_bar ny - q,     ny_dot = -r_bar nx + p.
  x = (p, q, nx, ny), u_k = tau_theta (2, 4 off) or tau_phi (1, 3 off): x_dot = A x + B u_k.
  n = e3 means the thrust axis points along z_d; the error (nx, ny) is ~(-tilt error about y,
  +tilt error about x). Fed back as (nx, ny) a / sin(a), a = acos(nz) the tilt error
  (tilt_error: the axis-angle error of PX4's AttitudeControl instead of its sine), so the
  restoring torque keeps growing to a = pi and the law answers in any attitude (no Euler
  angles, no configuration-space refusal): the recovery after a late detection starts from
  tens of degrees of tilt and ~10 rad/s (region of attraction: test_region_of_attraction.py).
* Discretised with a zero-order hold over the control period (10 ms), discrete LQR
  (scipy.linalg.solve_discrete_are) with Bryson weights (LqrWeights); u_k = -K x.
* Outer loop: a = a_d + K_d (v_d - v) + K_p (p_d - p) (paper world; altitude gains k_pz, k_dz
  of BirotorGains, i.e. (8) without its integral; planar gains of LqrWeights), then the thrust
  vector m (g e3 - a), its direction z_d (tilt from vertical clamped to gains.max_tilt_rad,
  vertical part >= gains.min_vertical_accel_mps2) and the thrust u = m (g e3 - a) . R e3 (its
  projection on the actual thrust axis). u, u_k -> (4a), (4c) (allocation.py) with the
  torque first: the thrust gives way when the pair saturates (_allocate).
* Limit (docs/birotor_stability.md): tau_k -> nx has the zeros s^2 + W r_bar = 0 and
  tau_k -> ny the zero s = 0; with H < I r_bar (consistent: W r_bar = -64 s^-2) nx has a
  right-half-plane zero at +8.0 rad/s, and whatever the weights the two slowest closed-loop
  poles stay near the stable roots of s^2 + |W - r_bar| s + W r_bar (-3.3 and -19.4 rad/s;
  paper sign: -3.4 +- 9.8j): the attitude loop cannot be made much faster than ~3 rad/s.

Assumptions: I_b diagonal (I_x, I_y may differ: W_x, W_y); the body z axis is
the thrust axis (no rotor tilt); the design uses the model's parameters (ModelParams) and the
yaw friction F_o,z and tilt friction of (1b) from LqrWeights (ModelParams does not carry F_o);
the gain is designed once, at the hover equilibrium (a design at the measured spin rate,
"frozen" at r = 1..15 rad/s, was tried and was less robust after a failure from hover: r
settles in I_z / F_o,z = 67 ms, faster than a frozen-r design assumes, and at r = 0 the
linearisation is not stabilisable: with the torque about one body axis the momentum about the
other is conserved); z_d is treated as constant by the attitude design (the outer loop is
slower: its bandwidth must stay well below the inner loop's slowest pole, ~3.3 rad/s on the
consistent model, see docs/birotor_stability.md); motors respond within the period, or with
the first-order lag LqrWeights.motor_time_constant_s that the design then includes (the
applied torque as a fifth state, estimated from the law's own commands); the command acts
from the sample on (no computation delay); the reaction torque of the rotor
accelerations is neglected, as in (1b); the SIGN of the rotor momentum is known (designed for
the other sign the loop is unstable on the simulator: stability_analysis.py). No integrator:
the only state is the applied-torque estimate of a lag-aware design (reset() zeroes it).
"""

from collections.abc import Mapping
from dataclasses import dataclass, fields
import functools
import math
from typing import Any

import numpy as np
from scipy.linalg import expm, solve_discrete_are

from birotor_control.allocation import PITCH_PAIR, ROLL_PAIR, birotor_squared_speed_tuple
from birotor_control.birotor_law import (
    BirotorOutput,
    BirotorPair,
    ControlledAxis,
)
from birotor_control.frames import PaperReference, PaperState
from birotor_control.params import BirotorGains, ModelParams
from birotor_node_kit.shared_parameters import GyroscopicModel
from birotor_node_kit.validation import check_non_negative, check_positive


def rotor_momentum_signs_frd(model: GyroscopicModel) -> tuple[float, ...]:
    """s_i of h = I_p sum_i s_i w_i (body FRD z component), motors 1..4."""
    return tuple(-s for s in GyroscopicModel(model).rotor_momentum_signs_flu())


@dataclass(frozen=True)
class LqrWeights:
    """
    Design of the momentum-aware law: LQR weights, outer-loop gains and the design model.

    Bryson weights (Q = diag(1 / max^2), R = 1 / max^2):
    rate_max_rad_s: acceptable tilting body rate p, q [rad/s].
    direction_max: acceptable thrust-direction error nx, ny [-] (the tilt error, rad). 0.3
      (was 0.05, a small-error design): weights for large errors. With 0.05 the gain on the
      direction is so high that the torque saturates for any tilt of tens of degrees and a
      roll rate of the uncontrolled axis of ~7 rad/s at 11 deg tilt is the most it catches;
      0.3 catches 10 rad/s there (the region-of-attraction test) at the price of a slower
      attitude (the main demo's tracking: docs/late_detection.md).
    torque_max_n_m: acceptable controlled torque [N m] (the pair gives ~0.5 N m at hover).
    Planar outer loop (the altitude uses BirotorGains.k_pz, k_dz):
    k_p_xy [1/s^2], k_d_xy [1/s]: a_xy = a_d,xy + k_d_xy e_dot_xy + k_p_xy e_xy. The default
    1.44 / 2.4 (1.2 rad/s, damping 1) keeps the loop ~3 times below the slowest attitude pole.
    Design model:
    yaw_friction_n_m_s: F_o,z of (1b) [N m s] (paper IV-A: 0.07); sets r_bar.
    tilt_friction_n_m_s: (F_o,x, F_o,y) [N m s] (paper: 0).
    gyroscopic_setting: sign of the rotor momentum (GyroscopicModel; default consistent).
    motor_time_constant_s: first-order lag T of the rotor speeds [s] (0: none, the paper).
      With T > 0 the design state gains the applied torque tau_a, tau_a_dot = (tau - tau_a)/T
      (w^2 lags as w does to first order: d(w^2) = 2 w dw), and the law runs that model on
      its own commands to estimate tau_a (it is not measured).
    """

    rate_max_rad_s: float = 10.0
    direction_max: float = 0.3
    torque_max_n_m: float = 0.3
    k_p_xy: float = 1.44
    k_d_xy: float = 2.4
    yaw_friction_n_m_s: float = 7e-2
    tilt_friction_n_m_s: tuple[float, float] = (0.0, 0.0)
    gyroscopic_setting: GyroscopicModel = GyroscopicModel.CONSISTENT
    motor_time_constant_s: float = 0.0

    def __post_init__(self) -> None:
        for name in ('rate_max_rad_s', 'direction_max', 'torque_max_n_m', 'k_p_xy', 'k_d_xy',
                     'yaw_friction_n_m_s'):
            check_positive(name, getattr(self, name))
        check_non_negative('motor_time_constant_s', self.motor_time_constant_s)
        tilt = tuple(float(v) for v in self.tilt_friction_n_m_s)
        if len(tilt) != 2:
            raise ValueError(f'tilt_friction_n_m_s must have 2 entries, got {tilt}')
        for axis, value in zip('xy', tilt, strict=True):
            check_non_negative(f'tilt_friction_n_m_s[{axis}]', value)
        object.__setattr__(self, 'tilt_friction_n_m_s', tilt)
        try:
            setting = GyroscopicModel(self.gyroscopic_setting)
        except ValueError:
            raise ValueError('gyroscopic_setting must be one of '
                             f'{[s.value for s in GyroscopicModel]}, '
                             f'got {self.gyroscopic_setting!r}') from None
        object.__setattr__(self, 'gyroscopic_setting', setting)

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> 'LqrWeights':
        """Build from a gains YAML mapping (lists accepted for tuples; unknown keys refused)."""
        names = {f.name for f in fields(cls)}
        unknown = set(mapping) - names
        if unknown:
            raise ValueError(f'LqrWeights: unknown keys {sorted(unknown)} '
                             f'(known: {sorted(names)})')
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in mapping.items()})


@dataclass(frozen=True)
class SpinEquilibrium:
    """
    The steady spin of the level hovering birotor (body FRD, SI units).

    thrust_n: u = m g. rotor_speed_rad_s: w_bar of each active rotor. spin_rate_rad_s: r_bar.
    rotor_momentum_n_m_s: h_bar (FRD z). body_momentum_n_m_s: I_z r_bar.
    total_momentum_n_m_s: I_z r_bar + h_bar. nutation_rad_s: (W_x, W_y).
    """

    thrust_n: float
    rotor_speed_rad_s: float
    spin_rate_rad_s: float
    rotor_momentum_n_m_s: float
    body_momentum_n_m_s: float
    total_momentum_n_m_s: float
    nutation_rad_s: tuple[float, float]


def spin_direction(axis: ControlledAxis) -> float:
    """sigma: +1 (2, 4 off: tau_psi = +c u / rho) or -1 (1, 3 off)."""
    return 1.0 if axis is ControlledAxis.PITCH else -1.0


def spin_equilibrium(model: ModelParams, weights: LqrWeights, axis: ControlledAxis,
                     spin_rate_rad_s: float | None = None) -> SpinEquilibrium:
    """The hover equilibrium; spin_rate_rad_s overrides r_bar (analysis of other spins)."""
    u = model.mass_kg * model.gravity_mps2
    w_bar = math.sqrt(u / (2.0 * model.thrust_coefficient))
    r_bar = spin_direction(axis) * model.drag_torque_coefficient * u / (
        model.thrust_coefficient * weights.yaw_friction_n_m_s)
    if spin_rate_rad_s is not None:
        r_bar = float(spin_rate_rad_s)
    signs = rotor_momentum_signs_frd(weights.gyroscopic_setting)
    pair = PITCH_PAIR if axis is ControlledAxis.PITCH else ROLL_PAIR
    h_bar = model.rotor_inertia_kg_m2 * w_bar * sum(signs[i - 1] for i in pair)
    ix, iy, iz = model.inertia_kg_m2
    return SpinEquilibrium(
        thrust_n=u, rotor_speed_rad_s=w_bar, spin_rate_rad_s=r_bar,
        rotor_momentum_n_m_s=h_bar, body_momentum_n_m_s=iz * r_bar,
        total_momentum_n_m_s=iz * r_bar + h_bar,
        nutation_rad_s=(((iz - iy) * r_bar + h_bar) / ix, ((iz - ix) * r_bar + h_bar) / iy))


def tilt_dynamics(model: ModelParams, weights: LqrWeights, axis: ControlledAxis,
                  equilibrium: SpinEquilibrium) -> tuple[np.ndarray, np.ndarray]:
    """Continuous (A (4, 4), B (4, 1)) of x = (p, q, nx, ny), input tau_phi or tau_theta."""
    ix, iy, _ = model.inertia_kg_m2
    fx, fy = weights.tilt_friction_n_m_s
    wx, wy = equilibrium.nutation_rad_s
    r = equilibrium.spin_rate_rad_s
    A = np.array([
        [-fx / ix, -wx, 0.0, 0.0],
        [wy, -fy / iy, 0.0, 0.0],
        [0.0, -1.0, 0.0, r],
        [1.0, 0.0, -r, 0.0],
    ])
    B = np.zeros((4, 1))
    if axis is ControlledAxis.PITCH:
        B[1, 0] = 1.0 / iy
    else:
        B[0, 0] = 1.0 / ix
    return A, B


def zero_order_hold(A: np.ndarray, B: np.ndarray, period_s: float
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH discretisation (Ad, Bd) from the exponential of [[A, B], [0, 0]] period_s."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = expm(M * period_s)
    return E[:n, :n], E[:n, n:]


def with_motor_lag(A: np.ndarray, B: np.ndarray, time_constant_s: float
                   ) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of (x, tau_a): the torque reaches the body through tau_a_dot = (u - tau_a) / T."""
    n = A.shape[0]
    A5 = np.zeros((n + 1, n + 1))
    A5[:n, :n] = A
    A5[:n, n] = B[:, 0]
    A5[n, n] = -1.0 / time_constant_s
    B5 = np.zeros((n + 1, 1))
    B5[n, 0] = 1.0 / time_constant_s
    return A5, B5


def lqr_cost(weights: LqrWeights) -> tuple[np.ndarray, np.ndarray]:
    """Bryson weights (Q (4, 4), or (5, 5) with the applied torque weighted as the input,
    R (1, 1))."""
    q_rate = 1.0 / weights.rate_max_rad_s**2
    q_dir = 1.0 / weights.direction_max**2
    q_torque = 1.0 / weights.torque_max_n_m**2
    diagonal = [q_rate, q_rate, q_dir, q_dir]
    if weights.motor_time_constant_s > 0.0:
        diagonal.append(q_torque)
    return np.diag(diagonal), np.array([[q_torque]])


def discrete_lqr(Ad: np.ndarray, Bd: np.ndarray, Q: np.ndarray, R: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """(K (1, 4), P (4, 4)) of u = -K x minimising sum x^T Q x + u^T R u (discrete ARE)."""
    P = solve_discrete_are(Ad, Bd, Q, R)
    K = np.linalg.solve(R + Bd.T @ P @ Bd, Bd.T @ P @ Ad)
    return K, P


@dataclass(frozen=True)
class AttitudeDesign:
    """One LQR design: the equilibrium, the ZOH model, the gain and the Riccati solution."""

    equilibrium: SpinEquilibrium
    A: np.ndarray
    B: np.ndarray
    Ad: np.ndarray
    Bd: np.ndarray
    K: np.ndarray
    P: np.ndarray

    def closed_loop_eigenvalues(self) -> np.ndarray:
        """Eigenvalues of Ad - Bd K (discrete)."""
        return np.linalg.eigvals(self.Ad - self.Bd @ self.K)


def design_attitude_lqr(model: ModelParams, weights: LqrWeights, axis: ControlledAxis,
                        period_s: float, spin_rate_rad_s: float | None = None
                        ) -> AttitudeDesign:
    """Linearise (1) about the steady spin, discretise (ZOH), solve the discrete LQR."""
    eq = spin_equilibrium(model, weights, axis, spin_rate_rad_s)
    A, B = tilt_dynamics(model, weights, axis, eq)
    if weights.motor_time_constant_s > 0.0:
        A, B = with_motor_lag(A, B, weights.motor_time_constant_s)
    Ad, Bd = zero_order_hold(A, B, period_s)
    Q, R = lqr_cost(weights)
    K, P = discrete_lqr(Ad, Bd, Q, R)
    return AttitudeDesign(eq, A, B, Ad, Bd, K, P)


@functools.lru_cache(maxsize=32)
def _shared_design(model: ModelParams, weights: LqrWeights, axis: ControlledAxis,
                   period_s: float) -> AttitudeDesign:
    """design_attitude_lqr, computed once per process for the same (frozen) arguments and
    shared read-only: a campaign's flights switch to the same law over and over, and each
    design solves a Riccati equation (about 20 ms)."""
    design = design_attitude_lqr(model, weights, axis, period_s)
    for array in (design.A, design.B, design.Ad, design.Bd, design.K, design.P):
        array.flags.writeable = False
    return design


def tilt_error(n: np.ndarray) -> tuple[float, float]:
    """
    The reduced-attitude error (nx, ny) scaled to the tilt angle: (nx, ny) * a / sin(a), with
    a = acos(nz) the angle between the thrust axis and z_d (PX4 AttitudeControl's tilt error
    is the same axis-angle, not its sine). Equal to (nx, ny) to second order near n = e3, it
    keeps growing up to a = pi, so the restoring torque does not fade past 90 deg; exactly
    inverted (nx = ny = 0, nz = -1) the axis is undefined and body x is taken.
    """
    nx, ny, nz = map(float, n)
    s = math.hypot(nx, ny)
    angle = math.atan2(s, nz)
    if s < 1e-9:
        return (angle, 0.0) if nz < 0.0 else (nx, ny)
    return nx * angle / s, ny * angle / s


class MomentumAwareController(BirotorPair):
    """
    Reduced-attitude LQR emergency law (module docstring); the interface of BirotorController.

    failed_motor: 1..4 (2 or 4 -> 2, 4 off, tau_theta; 1 or 3 -> 1, 3 off, tau_phi).
    update() is called every gains.control_period_s with the measured state and the reference
    (paper frames). Fields of BirotorOutput: desired_angle_rad is the tilt of z_d about the
    controlled body axis (the paper's theta_d (7b) or phi_d, from this law's acceleration),
    its rate and acceleration 0 (no filter); angle_error_rad = asin(nx) (pitch) or -asin(ny)
    (roll), i.e. e_theta / e_phi; angle_rate_error_rad_s = -q or -p; alpha_mps2 = 0 (no
    backstepping); lyapunov_derivative = -x^T (Q + K^T R K) x / T, the design-model decrease
    rate of the LQR value x^T P x.
    """

    def __init__(self, model: ModelParams, gains: BirotorGains, failed_motor: int,
                 lqr: LqrWeights | None = None) -> None:
        self._model = model
        self._gains = gains
        self._weights = LqrWeights() if lqr is None else lqr
        super().__init__(failed_motor)
        self._pair = PITCH_PAIR if self._axis is ControlledAxis.PITCH else ROLL_PAIR
        period = gains.control_period_s
        self._design = _shared_design(model, self._weights, self._axis, period)
        Q, R = lqr_cost(self._weights)
        self._K = self._design.K[0]
        # the gain and the LQR decrease's matrix Q + K^T R K as floats, for the per-period
        # arithmetic in update()
        self._K_floats = tuple(self._K.tolist())
        self._decrease_matrix = tuple(
            tuple(row) for row in (Q + np.outer(self._K, self._K) * R[0, 0]).tolist())
        lag = self._weights.motor_time_constant_s
        # tau_a of the lag model, advanced over each period by the torque applied in it
        self._lag_decay = math.exp(-period / lag) if lag > 0.0 else 0.0
        self._tau_applied = 0.0

    @property
    def design(self) -> AttitudeDesign:
        """The LQR design at the steady spin r_bar."""
        return self._design

    def reset(self) -> None:
        """Zero the estimate of the applied torque (the only state, with a motor lag)."""
        self._tau_applied = 0.0

    def desired_acceleration(self, state: PaperState, reference: PaperReference
                             ) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """Outer loop: (a, e = p_d - p) in the paper world, as floats (this runs every
        period, where float arithmetic is several times cheaper than numpy's on 3-vectors)."""
        g, w = self._gains, self._weights
        px, py, pz = state.p.tolist()
        vx, vy, vz = state.p_dot.tolist()
        pdx, pdy, pdz = reference.p_d.tolist()
        vdx, vdy, vdz = reference.v_d.tolist()
        adx, ady, adz = reference.a_d.tolist()
        e = (pdx - px, pdy - py, pdz - pz)
        a = (adx + w.k_d_xy * (vdx - vx) + w.k_p_xy * e[0],
             ady + w.k_d_xy * (vdy - vy) + w.k_p_xy * e[1],
             adz + g.k_dz * (vdz - vz) + g.k_pz * e[2])
        return a, e

    def thrust_direction(self, a: tuple[float, float, float]
                         ) -> tuple[tuple[float, float, float], float]:
        """(z_d, |m (g e3 - a)| / m) with the vertical floor and the tilt clamp of the gains."""
        fx, fy = -a[0], -a[1]
        fz = max(self._model.gravity_mps2 - a[2], self._gains.min_vertical_accel_mps2)
        horizontal = math.hypot(fx, fy)
        limit = fz * math.tan(self._gains.max_tilt_rad)
        if horizontal > limit:
            fx, fy = fx * (limit / horizontal), fy * (limit / horizontal)
        norm = math.sqrt(fx * fx + fy * fy + fz * fz)
        return (fx / norm, fy / norm, fz / norm), norm

    def update(self, state: PaperState, reference: PaperReference) -> BirotorOutput:
        """One control step; ValueError on a non-finite state/reference or one outside Q."""
        if not state.is_finite():
            raise ValueError('momentum law: non-finite state')
        if not reference.is_finite():
            raise ValueError('momentum law: non-finite reference')
        psi = float(state.eta[2])
        m = self._model.mass_kg
        a, e = self.desired_acceleration(state, reference)
        z_d, f_norm = self.thrust_direction(a)
        # n = R^T z_d: the desired thrust direction in the body
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = state.R.tolist()
        zx, zy, zz = z_d
        n = (r00 * zx + r10 * zy + r20 * zz, r01 * zx + r11 * zy + r21 * zz,
             r02 * zx + r12 * zy + r22 * zz)
        # thrust: the projection of the desired thrust vector on the actual thrust axis
        u = max(m * f_norm * n[2], m * self._gains.min_vertical_accel_mps2)
        p, q, r = state.omega_body.tolist()
        ex, ey = tilt_error(n)
        x = (p, q, ex, ey, self._tau_applied)[:len(self._K_floats)]
        tau = -sum([k * xi for k, xi in zip(self._K_floats, x, strict=True)])
        speeds, saturated, tau_applied = self._allocate(u, tau)
        decay = self._lag_decay
        self._tau_applied = decay * self._tau_applied + (1.0 - decay) * tau_applied
        # the desired angle about the controlled axis, as the paper's (7b) / Remark 1 define it
        c_psi, s_psi = math.cos(psi), math.sin(psi)
        zh = (c_psi * zx + s_psi * zy, -s_psi * zx + c_psi * zy, zz)
        if self._axis is ControlledAxis.PITCH:
            angle_d = math.atan2(zh[0], zh[2])
            angle_err = math.asin(max(-1.0, min(1.0, n[0])))
            rate_err = -q
        else:
            angle_d = math.atan2(-zh[1], zh[2])
            angle_err = -math.asin(max(-1.0, min(1.0, n[1])))
            rate_err = -p
        # x^T (Q + K^T R K) x
        decrease = sum([xi * sum([c * xj for c, xj in zip(row, x, strict=True)])
                        for xi, row in zip(x, self._decrease_matrix, strict=True)])
        error = np.array(e)
        error.setflags(write=False)
        speeds.setflags(write=False)
        return BirotorOutput(
            rotor_speeds_rad_s=speeds, thrust_n=u, tau_controlled_n_m=tau,
            controlled_axis=self._axis, desired_angle_rad=angle_d,
            desired_angle_rate_rad_s=0.0, desired_angle_accel_rad_s2=0.0,
            angle_error_rad=angle_err, angle_rate_error_rad_s=rate_err, alpha_mps2=0.0,
            lyapunov_derivative=-decrease / self._gains.control_period_s,
            position_error_m=error, saturated=saturated, motors_off=self._motors_off)

    def _allocate(self, u: float, tau: float) -> tuple[np.ndarray, tuple[bool, ...], float]:
        """
        (4a), (4c) with the torque first: the difference D = tau / (l rho) = w_+^2 - w_-^2 is
        limited to |D| <= w_max^2, then the sum S = u / rho to [|D|, 2 w_max^2 - |D|], so both
        squared speeds stay in [0, w_max^2] and the attitude keeps its authority when the
        thrust saturates (a tilted birotor that loses the attitude cannot recover the height
        anyway). saturated flags the motor(s) whose unlimited w^2 would have left that range.
        Returns (speeds (4,), saturated, applied tau).
        """
        model = self._model
        rho, arm = model.thrust_coefficient, model.arm_length_m
        w2_max = model.max_rotor_speed_sq
        raw = birotor_squared_speed_tuple(model, self._pair, u, tau)
        saturated = tuple((i + 1) not in self._motors_off and (raw[i] < 0.0 or raw[i] > w2_max)
                          for i in range(4))
        diff = min(max(tau / (arm * rho), -w2_max), w2_max)
        total = min(max(u / rho, abs(diff)), 2.0 * w2_max - abs(diff))
        squared = birotor_squared_speed_tuple(model, self._pair, total * rho, diff * arm * rho)
        speeds = np.array([math.sqrt(min(max(w2, 0.0), w2_max)) for w2 in squared])
        return speeds, saturated, diff * arm * rho
