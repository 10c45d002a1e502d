"""The controller node's parameter table and the supervisor built from its values (no ROS).

The node (controller_node.py) declares these parameters; the in-process engine resolves the
same table (birotor_node_kit.parameters.resolve_parameters) and builds the same supervisor.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict

from birotor_control.birotor_law import BirotorController
from birotor_control.momentum_law import LqrWeights, MomentumAwareController
from birotor_control.params import BirotorGains, EmergencyLaw, ModelParams, NominalGains
from birotor_control.supervisor import FlightControlSupervisor, LawId
from birotor_node_kit.parameters import (
    STAMP_PARAMETERS,
    ParameterError,
    ParameterSpec,
    dataclass_parameter_table,
    section,
)
from birotor_node_kit.shared_parameters import vehicle_parameter_table

_BIROTOR_DESCRIPTIONS = {
    'k_pz': ('altitude proportional gain (8)', '1/s^2'),
    'k_dz': ('altitude derivative gain (8)', '1/s'),
    'k_iz': ('altitude integral gain (paper Sec. IV-A: 0.01)', '1/s^3'),
    'k_b': ('backstepping gain (13), (16)', '1/s'),
    'k_v': ('planar virtual-velocity gain (14)', '1/s'),
    'k_ptheta': ('controlled-angle proportional gain (19)', '1/s^2'),
    'k_dtheta': ('controlled-angle derivative gain (19), on the error rate', '1/s'),
    'k_itheta': ('controlled-angle integral gain (paper Sec. IV-A: 100)', '1/s^3'),
    'control_period_s': ('sample time of the law', 's'),
    'filter_cutoff_rad_s': ('desired-angle second-order filter: natural frequency (not in '
                            'the paper)', 'rad/s'),
    'filter_damping': ('desired-angle filter: damping ratio', ''),
    'max_tilt_rad': ('bound on the desired angle', 'rad'),
    'min_vertical_accel_mps2': ('least upward acceleration demand kept in (7)', 'm/s^2'),
    'roll_aware_thrust': ('thrust from the controllable components with the measured roll '
                          "(True) or the paper's (7a) (False)", ''),
    'exact_xi_derivative': ('keep the psi_dot term of d(xi)/dt that (16) neglects', ''),
    'integral_limit': ('clamp of each integrator state', ''),
}
_NOMINAL_DESCRIPTIONS = {
    'position_gain': ('nominal law: position gain per unit mass', '1/s^2'),
    'velocity_gain': ('nominal law: velocity gain per unit mass', '1/s'),
    'position_integral_gain': ('nominal law: position integral gain', '1/s^3'),
    'integral_limit_m_s': ('nominal law: integrator clamp', 'm s'),
    'attitude_gain': ('nominal law: attitude gains per unit inertia (x, y, z)', '1/s^2'),
    'angular_rate_gain': ('nominal law: rate gains per unit inertia (x, y, z)', '1/s'),
    'max_tilt_rad': ('nominal law: tilt bound', 'rad'),
    'control_period_s': ('nominal law: sample time', 's'),
    'motor_time_constant_s': ('nominal law design: motor lag (caps roll/pitch at 0.9 / T)',
                              's'),
}

NODE_PARAMETERS = (
    ParameterSpec('control_period_s', 0.01, 'control period', 's', 1e-3, 0.1),
    ParameterSpec('emergency_law', EmergencyLaw.PAPER.value,
                  "birotor law: 'paper' (backstepping, Lippiello et al.) or 'momentum' "
                  '(momentum-aware reduced-attitude LQR)',
                  choices=tuple(law.value for law in EmergencyLaw)),
    ParameterSpec('input_sync', 'latest',
                  "'exact': wait for the setpoint and mode of each step (lock-step); "
                  "'latest': use the latest ones", choices=('exact', 'latest')),
    ParameterSpec('input_sync_timeout_s', 1.0,
                  "'exact' sync: wall time to wait before using the latest inputs", 's', 1e-3,
                  60.0),
    ParameterSpec('odometry_timeout_periods', 5,
                  'odometry is stale after this many periods without a message', '', 1, 1000),
    ParameterSpec('hold_last_command_s', 0.1,
                  'without valid odometry, hold the last command this long, then descend '
                  'blind', 's', 0.0, 10.0),
    ParameterSpec('max_position_jump_m', 0.5,
                  'odometry whose position jumps more than this per period is rejected', 'm',
                  1e-3, 100.0),
)


_MOMENTUM_DESCRIPTIONS = {
    'rate_max_rad_s': ('momentum law: LQR weight, acceptable tilting body rate', 'rad/s'),
    'direction_max': ('momentum law: LQR weight, acceptable thrust-direction error', ''),
    'torque_max_n_m': ('momentum law: LQR weight, acceptable controlled torque', 'N m'),
    'k_p_xy': ('momentum law: planar position gain', '1/s^2'),
    'k_d_xy': ('momentum law: planar velocity gain', '1/s'),
    'yaw_friction_n_m_s': ('momentum law design model: F_o,z (sets the spin rate)', 'N m s'),
    'tilt_friction_n_m_s': ('momentum law design model: F_o,x, F_o,y', 'N m s'),
    'gyroscopic_setting': ("momentum law design model: rotor-momentum sign ('consistent' "
                           "for a real vehicle, 'paper' to match the paper's simulation)", ''),
    'motor_time_constant_s': ('momentum law design model: motor lag (0 = none)', 's'),
}


def make_emergency_controller(law: EmergencyLaw | str, model: ModelParams,
                              gains: BirotorGains, failed_motor: int,
                              lqr: LqrWeights | None = None
                              ) -> BirotorController | MomentumAwareController:
    """Build the selected emergency law (same update()/reset() interface and output); a law
    that is not an EmergencyLaw is a ValueError naming the valid ones."""
    try:
        law = EmergencyLaw(law)
    except ValueError:
        raise ValueError(f'law must be one of {[v.value for v in EmergencyLaw]}, '
                         f'got {law!r}') from None
    if law is EmergencyLaw.PAPER:
        return BirotorController(model, gains, failed_motor)
    return MomentumAwareController(model, gains, failed_motor, lqr)


#: An emergency law's constructor: (model, gains, failed_motor) -> law.
EmergencyLawFactory = Callable[[ModelParams, BirotorGains, int],
                               BirotorController | MomentumAwareController]


def _law_factory(name: str, momentum: dict) -> tuple[LawId, EmergencyLawFactory]:
    """(law id, constructor with BirotorController's signature) of an emergency law."""
    law = EmergencyLaw(name)
    if law is EmergencyLaw.PAPER:
        return LawId.BIROTOR_PAPER, BirotorController
    weights = LqrWeights.from_mapping(momentum)

    def make(model: ModelParams, gains: BirotorGains,
             failed_motor: int) -> BirotorController | MomentumAwareController:
        return make_emergency_controller(law, model, gains, failed_motor, weights)
    return LawId.BIROTOR_LQR, make


#: The controller node's whole table.
PARAMETERS = (vehicle_parameter_table(asdict(ModelParams()))
              + dataclass_parameter_table('birotor', BirotorGains(), _BIROTOR_DESCRIPTIONS)
              + dataclass_parameter_table('nominal', NominalGains(), _NOMINAL_DESCRIPTIONS)
              + dataclass_parameter_table('momentum', LqrWeights(), _MOMENTUM_DESCRIPTIONS)
              + NODE_PARAMETERS + STAMP_PARAMETERS)


def supervisor_from_parameters(values: dict, prebuild_laws: bool = True
                               ) -> tuple[ModelParams, FlightControlSupervisor]:
    """The design model and the supervisor from the declared parameters (ParameterError on a
    bad value); prebuild_laws: FlightControlSupervisor's."""
    try:
        model = ModelParams.from_mapping(section(values, 'vehicle'))
        birotor_gains = BirotorGains.from_mapping(section(values, 'birotor'))
        nominal_gains = NominalGains(**section(values, 'nominal'))
        law_id, factory = _law_factory(values['emergency_law'], section(values, 'momentum'))
        supervisor = FlightControlSupervisor(
            model, birotor_gains, nominal_gains, law_id, factory,
            hold_last_command_s=values['hold_last_command_s'], prebuild_laws=prebuild_laws)
    except (ValueError, TypeError) as error:
        raise ParameterError(str(error)) from None
    return model, supervisor
