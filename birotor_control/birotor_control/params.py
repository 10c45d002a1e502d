"""
Plain, validated configuration of the flight-control core (no ROS).

``ModelParams`` is the controller's *design model* (Lippiello, Ruggiero, Serra 2014, Sec. IV-A:
an AscTec Pelican). Its field names are the ones of ``birotor_sim.vehicle.VehicleParams`` so
one vehicle YAML feeds both; ``from_mapping`` ignores the simulator-only keys.
``BirotorGains`` holds the paper's gains (Sec. IV-A) plus the values the paper does not give
(desired-angle filter, limits), each justified where it is defined. ``NominalGains`` holds the
gains of the four-rotor geometric controller (Lee, Leok, McClamroch 2010).
"""

from collections.abc import Mapping
from dataclasses import dataclass
import enum
import math
from typing import Any

from birotor_node_kit.validation import (
    check_non_negative,
    check_positive,
    check_range,
    from_mapping,
)


class EmergencyLaw(str, enum.Enum):
    """The emergency laws the controller's ``emergency_law`` parameter selects (and a
    scenario's ``controller.emergency_law``)."""

    PAPER = 'paper'  # the paper's backstepping law (birotor_law.BirotorController)
    MOMENTUM = 'momentum'  # the momentum-aware reduced-attitude LQR (momentum_law)

    def __str__(self) -> str:
        return self.value

# Keys of a vehicle mapping that only the simulator uses (the controller's design model (2)
# neglects the air friction F_o of (1b)).
SIM_ONLY_KEYS = frozenset({'friction_coefficients'})

# Roll/pitch natural frequency of the nominal law at most this over the motor time constant
# (NominalGains.motor_time_constant_s): measured stable with 30 ms (27 rad/s), not 40 rad/s.
LAG_BANDWIDTH_FACTOR = 0.9


@dataclass(frozen=True)
class ModelParams:
    """
    The controller's design model (paper Sec. IV-A values as defaults).

    mass_kg: m. inertia_kg_m2: diag(I_x, I_y, I_z) about the body axes (FRD and FLU share the
    diagonal). arm_length_m: l. thrust_coefficient: rho_u [N s^2/rad^2], u_i = rho_u w_i^2.
    drag_torque_coefficient: c [N m s^2/rad^2], tau_i = c w_i^2. rotor_inertia_kg_m2: I_p
    (not used by the design model (2), kept so the YAML is shared). max_rotor_speed_rad_s:
    the actuator limit (630 rad/s). gravity_mps2: g.
    """

    mass_kg: float = 1.2
    inertia_kg_m2: tuple[float, float, float] = (3.4e-3, 3.4e-3, 4.7e-3)
    arm_length_m: float = 0.21
    thrust_coefficient: float = 1.8e-5
    drag_torque_coefficient: float = 8e-7
    rotor_inertia_kg_m2: float = 3.4e-5
    max_rotor_speed_rad_s: float = 630.0
    gravity_mps2: float = 9.81

    def __post_init__(self) -> None:
        check_positive('mass_kg', self.mass_kg)
        inertia = tuple(float(v) for v in self.inertia_kg_m2)
        if len(inertia) != 3:
            raise ValueError(f'inertia_kg_m2 must have 3 entries (I_x, I_y, I_z), got {inertia}')
        for axis, value in zip('xyz', inertia, strict=True):
            check_positive(f'inertia_kg_m2[{axis}]', value)
        object.__setattr__(self, 'inertia_kg_m2', inertia)
        check_positive('arm_length_m', self.arm_length_m)
        check_positive('thrust_coefficient', self.thrust_coefficient)
        check_positive('drag_torque_coefficient', self.drag_torque_coefficient)
        check_non_negative('rotor_inertia_kg_m2', self.rotor_inertia_kg_m2)
        check_positive('max_rotor_speed_rad_s', self.max_rotor_speed_rad_s)
        check_positive('gravity_mps2', self.gravity_mps2)

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> 'ModelParams':
        """Build from a vehicle YAML mapping; simulator-only keys are ignored."""
        return from_mapping(cls, mapping, cls.__name__, SIM_ONLY_KEYS)

    @property
    def max_rotor_speed_sq(self) -> float:
        """w_max^2 [rad^2/s^2]."""
        return self.max_rotor_speed_rad_s**2


@dataclass(frozen=True)
class BirotorGains:
    """
    Gains of the emergency (birotor) law; defaults from paper Sec. IV-A where it gives them.

    Altitude (8) with integral: k_pz [1/s^2], k_dz [1/s], k_iz [1/s^3].
    Planar backstepping (14), (16): k_b [1/s], k_v [1/s].
    Controlled-angle PID (19): k_ptheta [1/s^2], k_dtheta [1/s], k_itheta [1/s^3] (used for
    the pitch or, after a failure of motor 1 or 3, for the roll).
    control_period_s: the sample time (10 ms in the paper).

    Not in the paper (chosen here):
    filter_cutoff_rad_s, filter_damping: the second-order low-pass that smooths theta_d and
      gives its first and second derivatives (Sec. III-D). The angle loop has omega_n = 8 rad/s
      (k_p = 64) and theta_d oscillates at the spin rate (~7 rad/s): the cutoff must sit well
      above both (its phase lag at 7 rad/s rotates the planar force by that angle), while the
      second derivative amplifies the measurement noise by ~cutoff^2 (case B: velocity noise
      through k_v + k_b gives ~0.02 rad of theta_d noise, i.e. ~cutoff^2 * 0.02 rad/s^2 of
      feedforward, against ~150 rad/s^2 of torque headroom at hover). 40 rad/s with
      damping 0.7 (Butterworth) keeps the lag at 7 rad/s at ~14 deg and the feedforward noise
      at ~30 rad/s^2; it is 4.6 times below the 314 rad/s Nyquist rate of 10 ms sampling.
    max_tilt_rad: bound on the desired angle (the paper's configuration space Q excludes
      +-pi/2; the planned landings need < 0.1 rad). 0.6 rad (34 deg) leaves > 80 % of the thrust
      vertical.
    min_vertical_accel_mps2: the thrust can only point "up": a_z - g is clamped to at most
      -min_vertical_accel_mps2 (0.2 g by default) so (7) stays in the right quadrant.
    roll_aware_thrust: True -> u = m sqrt(b1^2 + b3^2) / c_phi (exact controllable
      components); False -> the paper's (7a) u = m |a - g e3|.
    exact_xi_derivative: True keeps the psi_dot term of d(xi)/dt that (16) neglects.
    raw_angle_in_error: False (default) -> e_theta = filtered theta_d - theta, so the angle,
      rate and acceleration of the reference are one signal and (19) gives exactly
      e_ddot + k_d e_dot + k_p e = 0; True -> the unfiltered theta_d in e_theta (no filter lag
      in the proportional term: case A max error 0.45 cm instead of 0.58 cm).
    integral_limit: clamp of each integrator state (m s for z, rad s for the angle).
    """

    k_pz: float = 100.0
    k_dz: float = 10.0
    k_iz: float = 0.01
    k_b: float = 4.0
    k_v: float = 0.1
    k_ptheta: float = 64.0
    k_dtheta: float = 17.6
    k_itheta: float = 100.0
    control_period_s: float = 0.01
    filter_cutoff_rad_s: float = 40.0
    filter_damping: float = 0.7
    max_tilt_rad: float = 0.6
    min_vertical_accel_mps2: float = 1.962
    roll_aware_thrust: bool = True
    exact_xi_derivative: bool = False
    raw_angle_in_error: bool = False
    integral_limit: float = 1.0

    def __post_init__(self) -> None:
        for name in ('k_pz', 'k_dz', 'k_b', 'k_v', 'k_ptheta', 'k_dtheta',
                     'control_period_s', 'filter_cutoff_rad_s', 'filter_damping',
                     'min_vertical_accel_mps2', 'integral_limit'):
            check_positive(name, getattr(self, name))
        check_non_negative('k_iz', self.k_iz)
        check_non_negative('k_itheta', self.k_itheta)
        check_range('max_tilt_rad', self.max_tilt_rad, 1e-3, 1.4)
        nyquist = math.pi / self.control_period_s
        check_range('filter_cutoff_rad_s', self.filter_cutoff_rad_s, 1e-3, nyquist)
        if self.min_vertical_accel_mps2 >= 1e3:
            raise ValueError('min_vertical_accel_mps2 must be in (0, 1000)')
        # Routh-Hurwitz of s^3 + k_d s^2 + k_p s + k_i for both integrating loops.
        if self.k_dz * self.k_pz <= self.k_iz:
            raise ValueError('altitude gains: need k_dz * k_pz > k_iz (Routh-Hurwitz)')
        if self.k_dtheta * self.k_ptheta <= self.k_itheta:
            raise ValueError('angle gains: need k_dtheta * k_ptheta > k_itheta (Routh-Hurwitz)')

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> 'BirotorGains':
        """Build from a gains YAML mapping (unknown keys are refused)."""
        return from_mapping(cls, mapping, cls.__name__)


@dataclass(frozen=True)
class NominalGains:
    """
    Gains of the four-rotor geometric controller (Lee et al. 2010), normalised.

    The position gains are per unit mass (k_x = m * position_gain), the attitude gains per
    unit inertia (k_R = J * attitude_gain, element-wise), so they read as natural frequencies:
    position 3 rad/s (9 /s^2) with damping 0.9 (5.4 /s); roll/pitch 40 rad/s (1600 /s^2) with
    damping 0.8 (64 /s); yaw 6 rad/s (36 /s^2, 9.6 /s): the yaw torque authority c/(l rho) is
    ~20 times smaller than the tilt authority. Roll/pitch are as stiff as the rotors allow
    because a lost rotor is not known at once: until it is announced the nominal law alone
    fights its ~180 rad/s^2 of roll torque, and a stiffer loop tumbles more slowly (announced
    50 ms late, 32 deg of tilt at 40 rad/s against 51 deg at 20 rad/s; docs/late_detection.md).
    The limit is the sampling (10 ms: 40 rad/s keeps 0.4 rad of phase per period) and the
    motor lag:
    motor_time_constant_s [s]: first-order lag T of the rotor speeds (0: none). With T > 0 the
      roll/pitch natural frequency is capped at 0.9 / T, the damping kept (measured: 40 rad/s
      diverges with a 30 ms lag, 30 rad/s holds).
    position_integral_gain [1/s^3] with its clamp integral_limit_m_s [m s]: 4 puts the poles of
    s^3 + 5.4 s^2 + 9 s + 4 at -0.70 and -2.35 +- 0.43j (a smaller gain leaves a slow pole: 1
    gives -0.12, i.e. an integrator that unwinds in ~8 s after a transient).
    max_tilt_rad: bound on the angle between the desired thrust axis and the vertical.
    control_period_s: sample time.
    """

    position_gain: float = 9.0
    velocity_gain: float = 5.4
    position_integral_gain: float = 4.0
    integral_limit_m_s: float = 0.5
    attitude_gain: tuple[float, float, float] = (1600.0, 1600.0, 36.0)
    angular_rate_gain: tuple[float, float, float] = (64.0, 64.0, 9.6)
    max_tilt_rad: float = 0.6
    control_period_s: float = 0.01
    motor_time_constant_s: float = 0.0

    def __post_init__(self) -> None:
        check_positive('position_gain', self.position_gain)
        check_positive('velocity_gain', self.velocity_gain)
        check_non_negative('position_integral_gain', self.position_integral_gain)
        check_positive('integral_limit_m_s', self.integral_limit_m_s)
        for name in ('attitude_gain', 'angular_rate_gain'):
            values = tuple(float(v) for v in getattr(self, name))
            if len(values) != 3:
                raise ValueError(f'{name} must have 3 entries (roll, pitch, yaw), got {values}')
            for axis, value in zip('xyz', values, strict=True):
                check_positive(f'{name}[{axis}]', value)
            object.__setattr__(self, name, values)
        check_range('max_tilt_rad', self.max_tilt_rad, 1e-3, 1.4)
        check_positive('control_period_s', self.control_period_s)
        check_non_negative('motor_time_constant_s', self.motor_time_constant_s)

    def lag_limited_gains(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(attitude_gain, angular_rate_gain) with roll/pitch capped for the motor lag: the
        natural frequency sqrt(k) at most LAG_BANDWIDTH_FACTOR / T, the damping kept."""
        k_r, k_w = list(self.attitude_gain), list(self.angular_rate_gain)
        if self.motor_time_constant_s > 0.0:
            cap = LAG_BANDWIDTH_FACTOR / self.motor_time_constant_s
            for i in (0, 1):
                wn = math.sqrt(k_r[i])
                if wn > cap:
                    k_w[i] *= cap / wn
                    k_r[i] = cap * cap
        return tuple(k_r), tuple(k_w)

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> 'NominalGains':
        """Build from a gains YAML mapping (unknown keys are refused)."""
        return from_mapping(cls, mapping, cls.__name__)
