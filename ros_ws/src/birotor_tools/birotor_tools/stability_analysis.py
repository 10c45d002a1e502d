"""
Linearisation of the birotor's roll/pitch/spin dynamics about the steady spin.

Usage (from the repository root, after ``source ros_ws/env.sh``):
  python ros_ws/tools/stability_analysis.py   (or python -m
  birotor_tools.stability_analysis); the tests import its functions.

Every number comes from code: the plant is the simulator's own vector field and RK4 kernel
(birotor_sim.dynamics), the laws are the controllers' own code (or, for the paper's angle loop,
its own functions), and the Jacobians are central finite differences. Prints, for each
gyroscopic setting of the simulator (docs/conventions.md):

1. the steady spin: thrust, rotor speed, spin rate r_bar, body momentum I_z r_bar, rotor
   momentum h_bar = I_p sum s_i w_i and their sum, for a failure of motor 2 (2, 4 off) and of
   motor 1 (1, 3 off), all in body FRD;
2. the tilting-rate block of (1b) linearised about w = (0, 0, r_bar), from the simulator
   (d(p_dot, q_dot, r_dot)/d(p, q, r)), next to the analytic W = ((I_z - I) r_bar + h) / I of
   momentum_law.py, and the open-loop eigenvalues of x = (p, q, nx, ny);
3. the paper's law with its pitch loop closed (theta_d = 0: position on the reference) on the
   simulator: continuous eigenvalues of (phi, theta, p, q, r, int e_theta) and the sampled-data
   (10 ms, ZOH) ones, and how the least stable one moves with the rotor momentum;
4. the momentum-aware LQR: the design model's discrete closed loop Ad - Bd K, the
   sampled-data attitude loop with the controller's code on the simulator, and the full loop
   (position, velocity, attitude, rates: 11 states in the heading frame) about the hover.
"""

from collections.abc import Callable
from dataclasses import replace
import itertools
import math
import sys

import numpy as np
from numpy.typing import ArrayLike

from birotor_control.allocation import (
    PITCH_PAIR,
    ROLL_PAIR,
    birotor_squared_speeds,
    clamp_squared_speeds,
)
from birotor_control.birotor_law import (
    BirotorController,
    ControlledAxis,
    angle_acceleration_affine,
    axis_for_failed_motor,
    motors_off_for_axis,
    thrust_and_angle,
)
from birotor_control.frames import (
    RX_PI,
    PaperState,
    euler_rate_matrix_inverse,
    hold_reference_paper,
    paper_state_from_rep103,
    quaternion_wxyz_from_rotation,
    rotation_zyx,
)
from birotor_control.momentum_law import (
    LqrWeights,
    MomentumAwareController,
    design_attitude_lqr,
    spin_equilibrium,
)
from birotor_control.params import BirotorGains, ModelParams
from birotor_node_kit.shared_parameters import GyroscopicModel
from birotor_sim import dynamics
from birotor_sim.vehicle import VehicleParams

PERIOD_S = 0.01
PHYSICS_DT_S = 0.001
SETTINGS = tuple(model.value for model in GyroscopicModel)  # paper, consistent
_FLIP = np.array([1.0, -1.0, -1.0])


def model_from_vehicle(vehicle: VehicleParams) -> ModelParams:
    """The controller's design model with the simulator's vehicle values."""
    return ModelParams.from_mapping({f: getattr(vehicle, f) for f in
                                     vehicle.__dataclass_fields__})


def lqr_weights_for(setting: str, vehicle: VehicleParams) -> LqrWeights:
    """LqrWeights designed for a simulator setting (the vehicle's yaw friction F_o,z)."""
    return LqrWeights(gyroscopic_setting=GyroscopicModel(setting),
                      yaw_friction_n_m_s=vehicle.friction_coefficients[2],
                      tilt_friction_n_m_s=vehicle.friction_coefficients[:2])


def effectiveness_for(failed_motor: int) -> np.ndarray:
    """The failed motor at 0 (its partner is commanded to 0 by the laws)."""
    eff = np.ones(4)
    eff[failed_motor - 1] = 0.0
    return eff


def hover_spin_rate_frd(vehicle: VehicleParams, failed_motor: int) -> float:
    """r_bar = tau_psi / F_o,z at hover, body FRD z (+ for 2, 4 off; - for 1, 3 off)."""
    u = vehicle.mass_kg * vehicle.gravity_mps2
    sign = 1.0 if failed_motor in (2, 4) else -1.0
    return sign * vehicle.drag_torque_coefficient * u / (
        vehicle.thrust_coefficient * vehicle.friction_coefficients[2])


def sim_state(p_paper: ArrayLike, v_paper: ArrayLike, eta: ArrayLike, omega_frd: ArrayLike,
              speeds: ArrayLike) -> np.ndarray:
    """Simulator state (odom/FLU) from the paper's frames: positions, ZYX angles, FRD rates."""
    x = np.zeros(dynamics.STATE_SIZE)
    x[0:3] = np.asarray(p_paper, float) * _FLIP
    x[3:6] = np.asarray(v_paper, float) * _FLIP
    x[6:10] = quaternion_wxyz_from_rotation(RX_PI @ rotation_zyx(*eta) @ RX_PI)
    x[10:13] = np.asarray(omega_frd, float) * _FLIP
    x[13:17] = speeds
    return x


def paper_state(x: np.ndarray) -> PaperState:
    """The PaperState of a simulator state."""
    return paper_state_from_rep103(x[0:3], x[3:6], x[6:10], x[10:13])


class Plant:
    """The simulator's kernel for one setting and failure: one ZOH period or the field."""

    def __init__(self, vehicle: VehicleParams, setting: str, failed_motor: int) -> None:
        self.vehicle = vehicle
        self.setting = setting
        self.eff = effectiveness_for(failed_motor)
        self._prm, self._mix, self._hcoef = dynamics.pack_parameters(vehicle, setting)

    def step(self, x: np.ndarray, speeds: np.ndarray, period_s: float = PERIOD_S) -> np.ndarray:
        """x after period_s with the rotor speeds held (ground off)."""
        x = np.array(x, dtype=float)
        x[13:17] = speeds
        cmd = np.clip(np.asarray(speeds, float), 0.0, self.vehicle.max_rotor_speed_rad_s)
        n = int(round(period_s / PHYSICS_DT_S))
        dynamics.integrate(x, n, PHYSICS_DT_S, cmd, self.eff, self._prm, self._mix,
                           self._hcoef, np.zeros(dynamics.N_TOUCHDOWN))
        return x

    def omega_dot_frd(self, x: np.ndarray, speeds: np.ndarray) -> np.ndarray:
        """Body angular acceleration (FRD) of (1b) at x with the rotor speeds applied."""
        xs = np.array(x, dtype=float)
        xs[13:17] = speeds
        d = dynamics.state_derivative(xs, speeds, self.eff, self.vehicle, self.setting)
        return d[10:13] * _FLIP


def jacobian(fun: Callable[[np.ndarray], np.ndarray], y0: np.ndarray,
             eps: float = 1e-6) -> np.ndarray:
    """Central-difference Jacobian of fun at y0."""
    y0 = np.asarray(y0, dtype=float)
    f0 = np.asarray(fun(y0))
    J = np.zeros((f0.size, y0.size))
    for j in range(y0.size):
        d = np.zeros(y0.size)
        d[j] = eps
        J[:, j] = (np.asarray(fun(y0 + d)) - np.asarray(fun(y0 - d))) / (2.0 * eps)
    return J


# --------------------------------------------------------------------- the paper's angle loop
def paper_angle_loop_speeds(model: ModelParams, gains: BirotorGains, axis: ControlledAxis,
                            eta: np.ndarray, eta_dot: np.ndarray, omega_frd: np.ndarray,
                            integral: float) -> np.ndarray:
    """
    The paper's law (birotor_law.py) with the position on the reference: a = 0, so the desired
    angle is 0 and the filter rests at 0; the angle integrator after this step is
    integral + e dt (the law adds before it uses). Same functions as BirotorController.update.
    """
    phi, theta, _ = (float(v) for v in eta)
    u, _ = thrust_and_angle(axis, np.zeros(3), phi, theta, float(eta[2]), model.mass_kg,
                            model.gravity_mps2, gains.max_tilt_rad,
                            gains.min_vertical_accel_mps2, gains.roll_aware_thrust)
    k = 1 if axis is ControlledAxis.PITCH else 0
    e, e_dot = -float(eta[k]), -float(eta_dot[k])
    lim = gains.integral_limit
    integral_new = min(lim, max(-lim, integral + e * gains.control_period_s))
    tau_bar = gains.k_dtheta * e_dot + gains.k_ptheta * e + gains.k_itheta * integral_new
    yaw_sign = 1.0 if axis is ControlledAxis.PITCH else -1.0
    tau_psi = yaw_sign * model.drag_torque_coefficient * u / model.thrust_coefficient
    A, B = angle_acceleration_affine(axis, model.inertia_kg_m2, eta, eta_dot, omega_frd,
                                     tau_psi)
    pair = PITCH_PAIR if axis is ControlledAxis.PITCH else ROLL_PAIR
    squared = birotor_squared_speeds(model, pair, u, (tau_bar - B) / A)
    speeds, _ = clamp_squared_speeds(model, squared, motors_off_for_axis(axis))
    return speeds


def check_paper_angle_loop(vehicle: VehicleParams, failed_motor: int) -> float:
    """Max |speed difference| between paper_angle_loop_speeds and BirotorController (k_i = 0)."""
    model = model_from_vehicle(vehicle)
    gains = BirotorGains(k_itheta=0.0)
    axis = axis_for_failed_motor(failed_motor)
    eta = np.array([0.03, -0.02, 0.4])
    omega = np.array([0.2, -0.1, hover_spin_rate_frd(vehicle, failed_motor)])
    x = sim_state(np.zeros(3), np.zeros(3), eta, omega, np.zeros(4))
    state = paper_state(x)
    out = BirotorController(model, gains, failed_motor).update(state,
                                                                hold_reference_paper(state.p))
    mine = paper_angle_loop_speeds(model, gains, axis, state.eta, state.eta_dot,
                                   state.omega_body, 0.0)
    return float(np.max(np.abs(out.rotor_speeds_rad_s - mine)))


def _attitude_x(plant: Plant, y: np.ndarray, speeds: np.ndarray | None = None) -> np.ndarray:
    """Sim state of y = (phi, theta, p, q, r, ...) at the origin, psi = 0, at rest."""
    speeds = np.zeros(4) if speeds is None else speeds
    return sim_state(np.zeros(3), np.zeros(3), (y[0], y[1], 0.0), y[2:5], speeds)


def _paper_loop(vehicle: VehicleParams, setting: str, failed_motor: int,
                gains: BirotorGains | None
                ) -> tuple[BirotorGains, ModelParams, ControlledAxis, Plant, int]:
    """The paper's angle loop on the plant: gains, model, controlled axis, plant and the
    index of the controlled angle in y (the integrator's error)."""
    gains = BirotorGains() if gains is None else gains
    axis = axis_for_failed_motor(failed_motor)
    return (gains, model_from_vehicle(vehicle), axis, Plant(vehicle, setting, failed_motor),
            1 if axis is ControlledAxis.PITCH else 0)


def _angles_and_rates(y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(eta, omega, eta_dot) of y = (phi, theta, p, q, r, ...), psi = 0."""
    eta = np.array([y[0], y[1], 0.0])
    omega = np.asarray(y[2:5])
    return eta, omega, euler_rate_matrix_inverse(eta) @ omega


def paper_loop_field(vehicle: VehicleParams, setting: str, failed_motor: int = 2,
                     gains: BirotorGains | None = None) -> Callable:
    """Continuous closed loop y = (phi, theta, p, q, r, xi) -> y_dot (law applied instantly)."""
    gains, model, axis, plant, k = _paper_loop(vehicle, setting, failed_motor, gains)

    def field(y: np.ndarray) -> np.ndarray:
        eta, omega, eta_dot = _angles_and_rates(y)
        # continuous integrator: xi_dot = e; the law with 'integral + e dt' -> xi (dt -> 0)
        g0 = replace(gains, control_period_s=1e-12)
        speeds = paper_angle_loop_speeds(model, g0, axis, eta, eta_dot, omega, y[5])
        w_dot = plant.omega_dot_frd(_attitude_x(plant, y), speeds)
        return np.array([eta_dot[0], eta_dot[1], *w_dot, -y[k]])

    return field


def paper_loop_map(vehicle: VehicleParams, setting: str, failed_motor: int = 2,
                   gains: BirotorGains | None = None) -> Callable:
    """Sampled-data closed loop y_k = (phi, theta, p, q, r, xi) -> y_{k+1} (10 ms, ZOH)."""
    gains, model, axis, plant, k = _paper_loop(vehicle, setting, failed_motor, gains)

    def step(y: np.ndarray) -> np.ndarray:
        eta, omega, eta_dot = _angles_and_rates(y)
        speeds = paper_angle_loop_speeds(model, gains, axis, eta, eta_dot, omega, y[5])
        x1 = plant.step(_attitude_x(plant, y, speeds), speeds)
        s = paper_state(x1)
        return np.array([s.eta[0], s.eta[1], *s.omega_body,
                         y[5] - y[k] * gains.control_period_s])

    return step


def paper_loop_equilibrium(vehicle: VehicleParams, failed_motor: int = 2) -> np.ndarray:
    """(0, 0, 0, 0, r_bar, 0)."""
    return np.array([0.0, 0.0, 0.0, 0.0, hover_spin_rate_frd(vehicle, failed_motor), 0.0])


# ---------------------------------------------------------------------------- the LQR law
def lqr_controller(vehicle: VehicleParams, design_setting: str, failed_motor: int = 2,
                   gains: BirotorGains | None = None) -> MomentumAwareController:
    """The momentum-aware law designed for design_setting on the simulator's vehicle."""
    gains = BirotorGains() if gains is None else gains
    return MomentumAwareController(model_from_vehicle(vehicle), gains, failed_motor,
                                   lqr_weights_for(design_setting, vehicle))


def lqr_attitude_map(vehicle: VehicleParams, setting: str, design_setting: str,
                     failed_motor: int = 2) -> Callable:
    """Sampled-data attitude loop y = (phi, theta, p, q, r) (position held on the reference)."""
    ctrl = lqr_controller(vehicle, design_setting, failed_motor)
    plant = Plant(vehicle, setting, failed_motor)
    ref = hold_reference_paper(np.zeros(3))

    def step(y: np.ndarray) -> np.ndarray:
        x = _attitude_x(plant, y)
        speeds = ctrl.update(paper_state(x), ref).rotor_speeds_rad_s
        s = paper_state(plant.step(x, speeds))
        return np.array([s.eta[0], s.eta[1], *s.omega_body])

    return step


def lqr_full_map(vehicle: VehicleParams, setting: str, design_setting: str,
                 failed_motor: int = 2) -> Callable:
    """
    Sampled-data full loop about the hover at the origin, 11 states in the heading frame:
    y = (Rz(psi)^T p (3), Rz(psi)^T v (3), phi, theta, p, q, r). The loop is invariant under
    rotations about the vertical through the reference, so y evolves without psi.
    """
    ctrl = lqr_controller(vehicle, design_setting, failed_motor)
    plant = Plant(vehicle, setting, failed_motor)
    ref = hold_reference_paper(np.zeros(3))

    def step(y: np.ndarray) -> np.ndarray:
        x = sim_state(y[0:3], y[3:6], (y[6], y[7], 0.0), y[8:11], np.zeros(4))
        speeds = ctrl.update(paper_state(x), ref).rotor_speeds_rad_s
        s = paper_state(plant.step(x, speeds))
        c, sn = math.cos(s.eta[2]), math.sin(s.eta[2])
        Rz_T = np.array([[c, sn, 0.0], [-sn, c, 0.0], [0.0, 0.0, 1.0]])
        return np.concatenate([Rz_T @ s.p, Rz_T @ s.p_dot, s.eta[:2], s.omega_body])

    return step


def lqr_equilibrium(vehicle: VehicleParams, failed_motor: int = 2, full: bool = False
                    ) -> np.ndarray:
    """The hover at the origin with the steady spin."""
    att = np.array([0.0, 0.0, 0.0, 0.0, hover_spin_rate_frd(vehicle, failed_motor)])
    return np.concatenate([np.zeros(6), att]) if full else att


def discrete_eigenvalues(step: Callable, y0: np.ndarray) -> np.ndarray:
    """Eigenvalues of the Jacobian of a one-period map at its fixed point y0."""
    residual = float(np.max(np.abs(np.asarray(step(y0)) - y0)))
    if residual > 1e-9:
        raise ValueError(f'not a fixed point: |step(y0) - y0| = {residual:.3g}')
    return np.linalg.eigvals(jacobian(step, y0))


# ------------------------------------------------------------------------------- printing
def _fmt_c(values: np.ndarray) -> str:
    """Continuous eigenvalues, a conjugate pair once as a +- bj."""
    out = []
    for v in sorted(values, key=lambda z: (round(z.real, 6), z.imag)):
        if v.imag < -5e-3:
            continue
        out.append(f'{v.real:+.2f}+-{v.imag:.2f}j' if v.imag > 5e-3 else f'{v.real:+.2f}')
    return ', '.join(out)


def _fmt_d(values: np.ndarray, period_s: float = PERIOD_S) -> str:
    """Discrete eigenvalues by decreasing |lambda|, with s = ln(lambda) / T; pairs once."""
    out = []
    for v in sorted(values, key=lambda z: (-abs(z), z.imag)):
        s = np.log(complex(v)) / period_s
        if s.imag < -5e-3:
            continue
        text = f's={s.real:+.2f}+-{s.imag:.2f}j' if s.imag > 5e-3 else f's={s.real:+.2f}'
        out.append(f'|{abs(v):.4f}| ({text})')
    return ', '.join(out)


def _fmt_root(z: complex) -> str:
    if abs(z.real) >= abs(z.imag):
        return f's = +-{abs(z.real):.2f} (divergence)'
    return f's = +-{abs(z.imag):.2f}j (undamped oscillation)'


def zero_dynamics_rate(vehicle: VehicleParams, setting: str) -> complex:
    """
    Exact pitch tracking (theta = 0) leaves phi_ddot = -(H - I_x r_bar) r_bar / I_x phi
    (p = phi_dot, q = r_bar phi in (1b)); returns its root sqrt((I_x r_bar - H) r_bar / I_x):
    real (divergence) when H < I_x r_bar, imaginary (undamped oscillation) otherwise.
    """
    eq = spin_equilibrium(model_from_vehicle(vehicle), lqr_weights_for(setting, vehicle),
                          ControlledAxis.PITCH)
    ix = vehicle.inertia_kg_m2[0]
    r = eq.spin_rate_rad_s
    return np.sqrt(complex((ix * r - eq.total_momentum_n_m_s) * r / ix))


def critical_total_momentum(vehicle: VehicleParams) -> float:
    """H at which the paper's closed angle loop (paper sign, I_p scaled) turns stable."""
    def least_stable(scale: float) -> float:
        v = replace(vehicle, rotor_inertia_kg_m2=scale * vehicle.rotor_inertia_kg_m2)
        return float(max(paper_loop_eigenvalues(v, 'paper')[0].real))

    lo, hi = 0.0, 1.0
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if least_stable(mid) < 0.0 else (mid, hi)
    v = replace(vehicle, rotor_inertia_kg_m2=hi * vehicle.rotor_inertia_kg_m2)
    return spin_equilibrium(model_from_vehicle(v), lqr_weights_for('paper', v),
                            ControlledAxis.PITCH).total_momentum_n_m_s


def print_momenta(vehicle: VehicleParams) -> None:
    """Section 1."""
    model = model_from_vehicle(vehicle)
    print('1. Steady spin at hover (body FRD z components)')
    print('   setting     failure  u [N]  w_bar [rad/s]  r_bar [rad/s]  I_z r_bar   h_bar      '
          'H = sum  [N m s]  W [rad/s]  W + r_bar')
    for setting in SETTINGS:
        for failed in (2, 1):
            axis = axis_for_failed_motor(failed)
            eq = spin_equilibrium(model, lqr_weights_for(setting, vehicle), axis)
            print(f'   {setting:10s}  motor {failed}  {eq.thrust_n:5.2f}  '
                  f'{eq.rotor_speed_rad_s:10.1f}     {eq.spin_rate_rad_s:+8.3f}      '
                  f'{eq.body_momentum_n_m_s:+.4f}   {eq.rotor_momentum_n_m_s:+.4f}   '
                  f'{eq.total_momentum_n_m_s:+.4f}          {eq.nutation_rad_s[0]:+7.2f}    '
                  f'{eq.nutation_rad_s[0] + eq.spin_rate_rad_s:+7.2f}')
    print()


def print_linearisation(vehicle: VehicleParams) -> None:
    """Section 2."""
    model = model_from_vehicle(vehicle)
    print('2. Tilting rates of (1b) about w = (0, 0, r_bar), motor 2 failed, from the simulator')
    for setting in SETTINGS:
        r_bar = hover_spin_rate_frd(vehicle, 2)
        plant = Plant(vehicle, setting, 2)
        w_bar = vehicle.hover_rotor_speed_rad_s(2)
        speeds = np.array([w_bar, 0.0, w_bar, 0.0])

        def wdot(w: np.ndarray, plant: Plant = plant,
                 speeds: np.ndarray = speeds) -> np.ndarray:
            return plant.omega_dot_frd(_attitude_x(plant, np.array([0.0, 0.0, *w])), speeds)

        J = jacobian(wdot, np.array([0.0, 0.0, r_bar]))
        design = design_attitude_lqr(model, lqr_weights_for(setting, vehicle),
                                     ControlledAxis.PITCH, PERIOD_S)
        wx, wy = design.equilibrium.nutation_rad_s
        print(f'   {setting}: d(p_dot, q_dot, r_dot)/d(p, q, r) =')
        for row in J:
            print('      [' + ' '.join(f'{v:+9.4f}' for v in row) + ']')
        spin = -vehicle.friction_coefficients[2] / vehicle.inertia_kg_m2[2]
        print(f'     analytic: p_dot = -W_x q, q_dot = W_y p, W_x = {wx:+.4f}, W_y = {wy:+.4f}, '
              f'r_dot = -F_z/I_z r = {spin:+.3f} r')
        print(f'     open loop x = (p, q, nx, ny): {_fmt_c(np.linalg.eigvals(design.A))}; '
              f'spin mode {J[2, 2]:+.2f}')
    print()


def paper_loop_eigenvalues(vehicle: VehicleParams, setting: str, failed_motor: int = 2
                           ) -> tuple[np.ndarray, np.ndarray]:
    """(continuous, discrete) eigenvalues of the paper's closed angle loop."""
    y0 = paper_loop_equilibrium(vehicle, failed_motor)
    field = paper_loop_field(vehicle, setting, failed_motor)
    if float(np.max(np.abs(field(y0)))) > 1e-9:
        raise ValueError('paper loop: not an equilibrium')
    return (np.linalg.eigvals(jacobian(field, y0)),
            discrete_eigenvalues(paper_loop_map(vehicle, setting, failed_motor), y0))


def print_paper_loop(vehicle: VehicleParams) -> None:
    """Section 3."""
    print("3. The paper's law, pitch loop closed (theta_d = 0), motor 2 failed; state "
          '(phi, theta, p, q, r, int e_theta)')
    print(f'   check: angle-loop re-statement vs BirotorController.update: max |dw| = '
          f'{check_paper_angle_loop(vehicle, 2):.2e} rad/s')
    for setting in SETTINGS:
        cont, disc = paper_loop_eigenvalues(vehicle, setting)
        print(f'   {setting}: continuous {_fmt_c(cont)}')
        print(f'   {setting}: discrete   {_fmt_d(disc)}')
    print('   least stable continuous eigenvalue vs rotor momentum (I_p scaled; sign of the '
          'setting):')
    for setting in SETTINGS:
        row = []
        for scale in (0.0, 0.25, 0.5, 0.75, 0.9, 1.0):
            v = replace(vehicle, rotor_inertia_kg_m2=scale * vehicle.rotor_inertia_kg_m2)
            eq = spin_equilibrium(model_from_vehicle(v), lqr_weights_for(setting, v),
                                  ControlledAxis.PITCH)
            cont, _ = paper_loop_eigenvalues(v, setting)
            row.append(f'H={eq.total_momentum_n_m_s:+.4f}: {max(cont.real):+.2f}')
        print(f'   {setting:10s} ' + '; '.join(row))
    ix_r = vehicle.inertia_kg_m2[0] * hover_spin_rate_frd(vehicle, 2)
    print(f'   zero dynamics of exact pitch tracking (I_x r_bar = {ix_r:.4f} N m s): '
          + '; '.join(f'{s}: {_fmt_root(zero_dynamics_rate(vehicle, s))}' for s in SETTINGS))
    print(f"   the paper's loop is stable for H > {critical_total_momentum(vehicle):.4f} N m s "
          '(paper sign, I_p scaled)')
    print()


def print_lqr(vehicle: VehicleParams) -> None:
    """Section 4."""
    model = model_from_vehicle(vehicle)
    print('4. Momentum-aware LQR (designed for the setting it flies on unless said)')
    # The matched designs first (in detail), then each design flown on the other setting.
    for setting, design in sorted(itertools.product(SETTINGS, SETTINGS),
                                  key=lambda pair: pair[0] != pair[1]):
        if setting != design:
            full = discrete_eigenvalues(lqr_full_map(vehicle, setting, design, 2),
                                        lqr_equilibrium(vehicle, 2, full=True))
            print(f'   mismatch: designed {design}, flown on {setting}: max |lambda| = '
                  f'{np.max(np.abs(full)):.4f}')
            continue
        for failed in (2, 1):
            axis = axis_for_failed_motor(failed)
            lqr = design_attitude_lqr(model, lqr_weights_for(setting, vehicle), axis, PERIOD_S)
            print(f'   {setting}, motor {failed} ({axis}): K = '
                  + np.array2string(lqr.K[0], precision=3))
            print(f'     design model Ad - Bd K: {_fmt_d(lqr.closed_loop_eigenvalues())}')
            att = discrete_eigenvalues(lqr_attitude_map(vehicle, setting, setting, failed),
                                       lqr_equilibrium(vehicle, failed))
            print(f'     simulator, attitude loop (phi, theta, p, q, r): {_fmt_d(att)}')
            full = discrete_eigenvalues(lqr_full_map(vehicle, setting, setting, failed),
                                        lqr_equilibrium(vehicle, failed, full=True))
            print(f'     simulator, full loop (11 states): max |lambda| = '
                  f'{np.max(np.abs(full)):.4f}; {_fmt_d(full)}')
    print()


def main() -> int:
    """Print every section."""
    vehicle = VehicleParams()
    np.set_printoptions(linewidth=120)
    print_momenta(vehicle)
    print_linearisation(vehicle)
    print_paper_loop(vehicle)
    print_lqr(vehicle)
    return 0


if __name__ == '__main__':
    sys.exit(main())
