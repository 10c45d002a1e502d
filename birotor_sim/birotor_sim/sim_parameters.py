"""The simulator node's parameter table and the core objects built from its values (no ROS).

The node (sim_node.py) declares these parameters; the in-process engine resolves the same
table (birotor_node_kit.parameters.resolve_parameters) and builds the same Simulator.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
import math

from birotor_node_kit.parameters import ParameterError, ParameterSpec, section
from birotor_node_kit.shared_parameters import GyroscopicModel, vehicle_parameter_table
from birotor_sim.simulator import InitialState, NoiseConfig, SimConfig
from birotor_sim.vehicle import VehicleParams

VEHICLE_PARAMETERS = vehicle_parameter_table(asdict(VehicleParams()))

SIM_PARAMETERS = (
    ParameterSpec('physics_dt_s', 0.001, 'fixed RK4 step of the physics', 's', 1e-5, 0.01),
    ParameterSpec('control_period_s', 0.01,
                  'period of the state output and of the expected commands', 's', 1e-3, 0.1),
    ParameterSpec('gyroscopic_model', 'paper',
                  "rotor gyroscopic term: 'paper' = (1b) as printed, 'consistent' = from the "
                  'spin directions that give (3d) (docs/conventions.md)',
                  choices=tuple(m.value for m in GyroscopicModel)),
    ParameterSpec('motor_time_constant_s', 0.0, 'first-order motor lag (0 = off, as the paper)',
                  's', 0.0, 1.0),
    ParameterSpec('motor_rate_limit_rad_s2', 0.0,
                  'rotor acceleration limit (0 = no limit)', 'rad/s^2', 0.0, 1e7),
    ParameterSpec('command_delay_periods', 0,
                  'transport delay of the rotor commands (0 = applied at once, as the paper)',
                  'control periods', 0, 100),
    ParameterSpec('ground_enabled', True, 'ground plane on'),
    ParameterSpec('ground_height_m', 0.0, 'height of the ground plane in odom', 'm', -1e4, 1e4),
    ParameterSpec('noise.position_variance_m2', 0.0, 'measured position white-noise variance '
                  '(paper case B: 49e-6)', 'm^2', 0.0, 1.0),
    ParameterSpec('noise.velocity_variance_m2_s2', 0.0, 'measured velocity noise variance '
                  '(case B: 25e-4)', 'm^2/s^2', 0.0, 1.0),
    ParameterSpec('noise.orientation_variance_rad2', 0.0, 'measured orientation noise variance '
                  'about each body axis (case B: 3e-4)', 'rad^2', 0.0, 1.0),
    ParameterSpec('noise.angular_velocity_variance_rad2_s2', 0.0, 'measured body-rate noise '
                  'variance (case B: 2.7e-3)', 'rad^2/s^2', 0.0, 1.0),
    ParameterSpec('seed', 0, 'seed of the sensor noise and of the wind gusts', '', 0,
                  2**31 - 1),
    ParameterSpec('air_drag_coefficients_n_s_m', [0.0, 0.0, 0.0],
                  'translational air friction per base_link axis, on the velocity relative '
                  'to the air (0 = none, as the paper)', 'N s/m', 0.0, 100.0, length=3),
    ParameterSpec('wind.velocity_mps', [0.0, 0.0, 0.0], 'steady wind in odom', 'm/s', -50.0,
                  50.0, length=3),
    ParameterSpec('wind.gust_std_mps', [0.0, 0.0, 0.0], 'RMS gust speed per odom axis '
                  '(0 = no gusts)', 'm/s', 0.0, 20.0, length=3),
    ParameterSpec('wind.gust_time_constant_s', 1.0, 'correlation time of the gusts '
                  '(first-order spectrum)', 's', 0.01, 100.0),
    ParameterSpec('initial.position_m', [0.0, 0.0, 1.0], 'initial position in odom', 'm',
                  -1e4, 1e4, length=3),
    ParameterSpec('initial.velocity_mps', [0.0, 0.0, 0.0], 'initial velocity in odom', 'm/s',
                  -100.0, 100.0, length=3),
    ParameterSpec('initial.roll_rad', 0.0, 'initial roll (REP 103)', 'rad', -1.5, 1.5),
    ParameterSpec('initial.pitch_rad', 0.0, 'initial pitch (REP 103)', 'rad', -1.5, 1.5),
    ParameterSpec('initial.yaw_rad', 0.0, 'initial yaw (REP 103)', 'rad', -math.pi, math.pi),
    ParameterSpec('initial.angular_velocity_rad_s', [0.0, 0.0, 0.0],
                  'initial body rates in base_link (FLU)', 'rad/s', -100.0, 100.0, length=3),
    ParameterSpec('initial.rotor_speeds_rad_s', [0.0, 0.0, 0.0, 0.0],
                  'initial rotor speeds, motor 1..4', 'rad/s', 0.0, 1e5, length=4),
    ParameterSpec('lockstep', False, 'advance only when the command for the step arrived'),
    ParameterSpec('lockstep_timeout_s', 5.0,
                  'wall time to wait for a step command before failing', 's', 0.01, 3600.0),
    ParameterSpec('real_time_factor', 1.0, 'speed of the real-time mode (1 = real time)', '',
                  0.01, 100.0),
    ParameterSpec('lockstep_real_time_factor', 0.0,
                  'lock-step at most this many times real time (0 = as fast as the graph)', '',
                  0.0, 1000.0),
    ParameterSpec('wait_for_subscribers', 0,
                  'start only once this many subscriptions match on odometry', '', 0, 100),
    ParameterSpec('startup_settle_s', 0.5,
                  'wall time to wait after the subscribers matched, so that every reader has '
                  'matched this writer too before the first state', 's', 0.0, 10.0),
    ParameterSpec('paused', False,
                  'hold the first step until this is set to false at run time (start-up '
                  'only: pausing a running simulation is refused)', read_only=False),
    ParameterSpec('hold_until_commanded', True,
                  'real time: the time runs but the vehicle is held in its initial state (on '
                  'a stand) until a rotor command drives a rotor, so that a vehicle started '
                  'in the air is not dropped before the flight software flies it'),
    ParameterSpec('end_time_s', 0.0, 'stop advancing at this sim time (0 = never)', 's', 0.0,
                  1e6),
    ParameterSpec('visualization_rate_hz', 10.0,
                  'sim-time rate of the transform and markers for Foxglove', 'Hz', 0.1, 1000.0),
    ParameterSpec('trail_length', 2000, 'poses kept in the flown trail', '', 2, 100000),
    ParameterSpec('trail_rate_hz', 1.0, 'sim-time rate at which the flown trail is published',
                  'Hz', 0.01, 100.0),
)

#: The simulator node's whole table.
PARAMETERS = VEHICLE_PARAMETERS + SIM_PARAMETERS


def vehicle_from_parameters(values: dict) -> VehicleParams:
    """The core's VehicleParams from the 'vehicle.*' parameters."""
    try:
        return VehicleParams.from_mapping(section(values, 'vehicle'))
    except ValueError as error:
        raise ParameterError(str(error)) from None


@dataclass(frozen=True)
class SimulationSetup:
    """What a simulator is built from: the vehicle (the truth), the run's settings, the
    initial state, and the control period [s] at which it is stepped."""

    vehicle: VehicleParams
    config: SimConfig
    initial: InitialState
    period_s: float

    @property
    def period_ns(self) -> int:
        """The physics step, ns."""
        return round(self.period_s * 1e9)


def simulation_from_parameters(values: dict) -> SimulationSetup:
    """The simulator's setup from its declared parameters (ParameterError on a bad value)."""
    vehicle = vehicle_from_parameters(values)
    period_s = values['control_period_s']
    steps = period_s / values['physics_dt_s']
    if abs(steps - round(steps)) > 1e-9:
        raise ParameterError(
            f"parameter 'control_period_s' = {period_s} must be a whole number of "
            f"'physics_dt_s' = {values['physics_dt_s']}")
    try:
        noise = NoiseConfig(
            position_variance_m2=values['noise.position_variance_m2'],
            velocity_variance_m2_s2=values['noise.velocity_variance_m2_s2'],
            orientation_variance_rad2=values['noise.orientation_variance_rad2'],
            angular_velocity_variance_rad2_s2=values['noise.angular_velocity_variance_rad2_s2'])
        config = SimConfig(
            physics_dt_s=values['physics_dt_s'],
            gyroscopic_model=GyroscopicModel(values['gyroscopic_model']),
            motor_time_constant_s=values['motor_time_constant_s'],
            motor_rate_limit_rad_s2=values['motor_rate_limit_rad_s2'] or math.inf,
            ground_enabled=values['ground_enabled'],
            ground_height_m=values['ground_height_m'], noise=noise, seed=values['seed'],
            air_drag_coefficients_n_s_m=tuple(values['air_drag_coefficients_n_s_m']),
            wind_velocity_mps=tuple(values['wind.velocity_mps']),
            wind_gust_std_mps=tuple(values['wind.gust_std_mps']),
            wind_gust_time_constant_s=values['wind.gust_time_constant_s'])
        initial = InitialState(
            position_m=tuple(values['initial.position_m']),
            velocity_mps=tuple(values['initial.velocity_mps']),
            roll_rad=values['initial.roll_rad'], pitch_rad=values['initial.pitch_rad'],
            yaw_rad=values['initial.yaw_rad'],
            angular_velocity_rad_s=tuple(values['initial.angular_velocity_rad_s']),
            rotor_speeds_rad_s=tuple(values['initial.rotor_speeds_rad_s']))
    except ValueError as error:
        raise ParameterError(str(error)) from None
    return SimulationSetup(vehicle, config, initial, period_s)
