"""The mode manager node's parameter table and the configuration built from its values.

No ROS: the node (mode_manager_node.py) declares these parameters; the in-process engine
resolves the same table (birotor_node_kit.parameters.resolve_parameters) and builds the same
ModeManager.
"""

from __future__ import annotations

from dataclasses import asdict
import math

from birotor_control.failure_detector import (
    GYROSCOPIC_MODELS,
    FailureDetectorConfig,
    config_from_mapping,
)
from birotor_control.mode_manager import (
    FlightModeId,
    ModeManagerConfig,
    scheduled_faults_from_lists,
)
from birotor_control.params import ModelParams
from birotor_node_kit.parameters import (
    STAMP_PARAMETERS,
    ParameterError,
    ParameterSpec,
    section,
)
from birotor_node_kit.shared_parameters import LOOKAHEAD_PARAMETER, vehicle_parameter_table

_DEFAULTS = ModeManagerConfig()
_DETECTOR = FailureDetectorConfig()

# The failure detector (failure_detector.py) and the switch it drives; the vehicle.*
# parameters (the vehicle file) are its model (3).
DETECTOR_PARAMETERS = (
    ParameterSpec('faults_annunciated', _DEFAULTS.faults_annunciated,
                  'true: scheduled faults are announced after detection_latency_s (the '
                  "paper's assumption, PX4 SYS_FAIL_MOT_OFF 'off'); false: nobody tells the "
                  'flight software, the detector must find them'),
    ParameterSpec('detector.enabled', True,
                  'run the failure detector (required with faults_annunciated false)'),
    ParameterSpec('detector_min_height_m', _DEFAULTS.detector_min_height_m,
                  'no detection below this height above ground (contact forces)', 'm', 0.0,
                  100.0),
    ParameterSpec('command_sync', 'latest',
                  "'exact' (lock-step): wait for the controller state of the previous step "
                  "before stepping on an odometry; 'latest': use what has come",
                  choices=('exact', 'latest')),
    ParameterSpec('command_sync_timeout_s', 1.0,
                  "'exact': wall time to wait for it, then step without it", 's', 1e-3, 60.0),
    ParameterSpec('detector.rate_noise_sigma_rad_s', _DETECTOR.rate_noise_sigma_rad_s,
                  'gyro white noise, 1 sigma per axis (0: noise-free)', 'rad/s', 0.0, 10.0),
    ParameterSpec('detector.velocity_noise_sigma_mps', _DETECTOR.velocity_noise_sigma_mps,
                  'velocity white noise, 1 sigma per axis (0: noise-free)', 'm/s', 0.0, 10.0),
    ParameterSpec('detector.disturbance_rad_s2', _DETECTOR.disturbance_rad_s2,
                  'unmodelled angular acceleration (gusts), 1 sigma', 'rad/s^2', 0.0, 1e3),
    ParameterSpec('detector.disturbance_vertical_mps2', _DETECTOR.disturbance_vertical_mps2,
                  'unmodelled vertical acceleration, 1 sigma', 'm/s^2', 0.0, 100.0),
    ParameterSpec('detector.inertia_uncertainty', _DETECTOR.inertia_uncertainty,
                  'relative bound on the inertia error (0: exact model)', '', 0.0, 1.0),
    ParameterSpec('detector.thrust_uncertainty', _DETECTOR.thrust_uncertainty,
                  'relative bound on the thrust coefficient / mass error (0: exact)', '', 0.0,
                  1.0),
    ParameterSpec('detector.threshold_sigma', _DETECTOR.threshold_sigma,
                  'flag a motor at loss - mismatch band >= this many sigma', '', 0.1, 100.0),
    ParameterSpec('detector.dwell_s', _DETECTOR.dwell_s,
                  'a flag must hold this long before a decision (0: at once)', 's', 0.0, 10.0),
    ParameterSpec('detector.failure_loss', _DETECTOR.failure_loss,
                  'loss (1 - effectiveness) at or above which a failure is decided', '', 0.01,
                  1.0),
    ParameterSpec('detector.min_loss', _DETECTOR.min_loss,
                  'smallest loss flagged (0: no lower bound)', '', 0.0, 1.0),
    ParameterSpec('detector.isolation_min_share', _DETECTOR.isolation_min_share,
                  "share of the whitened residual the motor's signature must explain", '',
                  0.0, 0.99),
    ParameterSpec('detector.slow_window_s', _DETECTOR.slow_window_s,
                  'partial-loss window (0: off; else >= two control periods)', 's', 0.0, 10.0),
    ParameterSpec('detector.max_gap_s', _DETECTOR.max_gap_s,
                  'samples further apart reset the filters and dwell (0: no check)', 's', 0.0,
                  10.0),
    ParameterSpec('detector.motor_time_constant_s', _DETECTOR.motor_time_constant_s,
                  'first-order rotor lag of the model (0: none)', 's', 0.0, 1.0),
    ParameterSpec('detector.gyroscopic_model', _DETECTOR.gyroscopic_model,
                  'rotor momentum of the model (docs/conventions.md)',
                  choices=GYROSCOPIC_MODELS),
) + vehicle_parameter_table({**asdict(ModelParams()), 'friction_coefficients': [0.0] * 3})

PARAMETERS = (
    ParameterSpec('control_period_s', _DEFAULTS.control_period_s, 'control period', 's',
                  1e-3, 0.1),
    ParameterSpec('detection_latency_s', _DEFAULTS.detection_latency_s,
                  'time from a fault onset to its detection (the modelled detector)', 's',
                  0.0, 10.0),
    ParameterSpec('failure_effectiveness_threshold',
                  _DEFAULTS.failure_effectiveness_threshold,
                  'effectiveness below which a fault is a failure (birotor); above it is a '
                  'partial loss the nominal law tolerates', '', 1e-6, 1.0),
    ParameterSpec('faults.motors', [0], 'scheduled faults: motor of each (1..4; [0] = none)',
                  '', 0, 4),
    ParameterSpec('faults.effectiveness', [0.0], 'scheduled faults: effectiveness of each',
                  '', 0.0, 1.0),
    ParameterSpec('faults.onset_time_s', [0.0], 'scheduled faults: onset time of each', 's',
                  0.0, 1e6),
    ParameterSpec('start_mode', 'nominal',
                  "'nominal', or 'emergency_landing' for the paper's case studies",
                  choices=('nominal', 'emergency_landing')),
    ParameterSpec('initial_failed_motor', 0,
                  'failed motor when starting in emergency_landing (1..4)', '', 0, 4),
    ParameterSpec('touchdown_height_m', _DEFAULTS.touchdown_height_m,
                  'touchdown from the state: height above ground below this', 'm', 1e-4, 10.0),
    ParameterSpec('touchdown_speed_mps', _DEFAULTS.touchdown_speed_mps,
                  'touchdown from the state: speed below this', 'm/s', 1e-4, 10.0),
    ParameterSpec('touchdown_dwell_s', _DEFAULTS.touchdown_dwell_s,
                  'touchdown from the state: for this long', 's', 0.0, 10.0),
    ParameterSpec('ground_height_m', _DEFAULTS.ground_height_m, 'ground height in odom', 'm',
                  -1e4, 1e4),
    ParameterSpec('disarm_delay_s', _DEFAULTS.disarm_delay_s, 'LANDED -> DISARMED after',
                  's', 0.0, 60.0),
    ParameterSpec('odometry_timeout_periods', _DEFAULTS.odometry_timeout_periods,
                  'odometry is stale after this many periods without a sample', '', 1, 1000),
    ParameterSpec('max_position_jump_m', _DEFAULTS.max_position_jump_m,
                  'implausible position jump per period', 'm', 1e-3, 100.0),
    ParameterSpec('max_velocity_jump_mps', _DEFAULTS.max_velocity_jump_mps,
                  'implausible velocity jump per period', 'm/s', 1e-3, 100.0),
    LOOKAHEAD_PARAMETER,
    ParameterSpec('recovery.enabled', True,
                  'after the failure, right the vehicle holding the switch position '
                  '(RECOVERY) before planning the landing from the recovered state'),
    ParameterSpec('recovery.max_tilt_rad', _DEFAULTS.recovery_max_tilt_rad,
                  'recovered: thrust axis within this of the vertical', 'rad', 1e-3, math.pi),
    ParameterSpec('recovery.max_tilt_rate_rad_s', _DEFAULTS.recovery_max_tilt_rate_rad_s,
                  'recovered: tilting body rates |(p, q)| below this', 'rad/s', 1e-3, 100.0),
    ParameterSpec('recovery.max_speed_mps', _DEFAULTS.recovery_max_speed_mps,
                  'recovered: speed below this', 'm/s', 1e-3, 100.0),
    ParameterSpec('recovery.dwell_s', _DEFAULTS.recovery_dwell_s,
                  'recovered: the three conditions hold this long', 's', 0.0, 10.0),
    ParameterSpec('recovery.timeout_s', _DEFAULTS.recovery_timeout_s,
                  'RECOVERY ends after this even if not recovered (landing planned anyway)',
                  's', 1e-3, 60.0),
    ParameterSpec('failsafe_disarm_s', _DEFAULTS.failsafe_disarm_s,
                  'in flight without valid odometry this long -> DISARMED (0 = never)', 's',
                  0.0, 1e6),
) + STAMP_PARAMETERS + DETECTOR_PARAMETERS


def config_from_parameters(values: dict) -> ModeManagerConfig:
    """ModeManagerConfig from the declared parameters (ParameterError on a bad value)."""
    motors = values['faults.motors']
    lists = ('faults.motors', 'faults.effectiveness', 'faults.onset_time_s')
    if motors != [0] and len({len(values[name]) for name in lists}) != 1:
        raise ParameterError(
            'parameters ' + ', '.join(f"'{name}'" for name in lists) + ' must have the same '
            'length (one entry per fault), got ' + ', '.join(str(len(values[name]))
                                                             for name in lists))
    try:
        if motors == [0]:
            faults = ()
        else:
            faults = scheduled_faults_from_lists(
                motors, values['faults.effectiveness'], values['faults.onset_time_s'])
        return ModeManagerConfig(
            control_period_s=values['control_period_s'],
            detection_latency_s=values['detection_latency_s'],
            failure_effectiveness_threshold=values['failure_effectiveness_threshold'],
            scheduled_faults=tuple(faults),
            start_mode=FlightModeId[values['start_mode'].upper()],
            initial_failed_motor=values['initial_failed_motor'],
            touchdown_height_m=values['touchdown_height_m'],
            touchdown_speed_mps=values['touchdown_speed_mps'],
            touchdown_dwell_s=values['touchdown_dwell_s'],
            ground_height_m=values['ground_height_m'],
            disarm_delay_s=values['disarm_delay_s'],
            odometry_timeout_periods=values['odometry_timeout_periods'],
            max_position_jump_m=values['max_position_jump_m'],
            max_velocity_jump_mps=values['max_velocity_jump_mps'],
            failsafe_disarm_s=values['failsafe_disarm_s'] or math.inf,
            recovery_enabled=values['recovery.enabled'],
            recovery_max_tilt_rad=values['recovery.max_tilt_rad'],
            recovery_max_tilt_rate_rad_s=values['recovery.max_tilt_rate_rad_s'],
            recovery_max_speed_mps=values['recovery.max_speed_mps'],
            recovery_dwell_s=values['recovery.dwell_s'],
            recovery_timeout_s=values['recovery.timeout_s'],
            faults_annunciated=values['faults_annunciated'],
            detector=_detector_config(values),
            detector_min_height_m=values['detector_min_height_m'])
    except ValueError as error:
        raise ParameterError(str(error)) from None


def _detector_config(values: dict) -> FailureDetectorConfig | None:
    """The detector's configuration from the values (None: disabled)."""
    if not values['detector.enabled']:
        return None
    fields = {k: v for k, v in section(values, 'detector').items() if k != 'enabled'}
    return config_from_mapping(fields, section(values, 'vehicle'), values['control_period_s'])
