"""Scenario files: everything one run needs, validated, turned into each node's parameters.

Plain Python (no ROS). A scenario is a YAML mapping (UTF-8; a key given twice in one mapping
is an error); every key is listed in SCHEMA below, an unknown key or a value of the wrong
type or range is an error that names the key (e.g.
``fault.onsett_s: unknown key (known: motor, effectiveness, onset_time_s, ...)``). The
controller's gain groups and the mode manager's overrides are checked against the names the
nodes declare (``controller.birotor.k_nonexistent: unknown key``); their values are passed
through and refused by the node with its parameter name and range.

Top-level keys (units in the names; see ros_ws/scenarios/*.yaml for commented examples):
  name, description        -- identification (name: letters, digits, '-', '_')
  vehicle_file              -- ROS 2 params file with the `vehicle.*` parameters, relative to the
                               repository root (default birotor_sim/config/pelican.yaml)
  duration_s                -- sim time after which the run ends (it ends earlier, 1 s of sim
                               time after DISARMED)
  lockstep                  -- true: deterministic, faster than real time (default); false:
                               real time (`--real-time` on the command line)
  real_time_factor          -- speed of the real-time mode
  seed                      -- sensor-noise seed
  physics                   -- physics_dt_s, control_period_s, gyroscopic_model (paper |
                               consistent), motor_time_constant_s, motor_rate_limit_rad_s2,
                               ground_enabled, ground_height_m, command_delay_periods
                               (transport delay of the rotor commands, control periods),
                               air_drag_coefficients_n_s_m (translational air friction per
                               base_link axis, N s/m; 0 = none, as the paper; the simulator's
                               only)
  wind                      -- velocity_mps (steady, odom), gust_std_mps (RMS per odom axis),
                               gust_time_constant_s; seeded by `seed`; acts through the air
                               friction only, so it needs physics.air_drag_coefficients_n_s_m
  mismatch                  -- plant/model mismatch: the simulator's vehicle differs from the
                               controller's (the vehicle file) by these factors: mass_factor,
                               inertia_factor, arm_length_factor, thrust_coefficient_factor,
                               drag_torque_coefficient_factor, rotor_inertia_factor (1 = none;
                               the motor lag the controller does not model is
                               physics.motor_time_constant_s)
  noise                     -- 'none', 'paper_case_b', or a mapping of the four variances
  initial                   -- position_m, velocity_mps, roll_rad, pitch_rad, yaw_rad,
                               angular_velocity_rad_s, rotor_speeds_rad_s (or 'hover')
  mission                   -- waypoints_m (list of [x, y, z]), segment_duration_s, dwell_s,
                               yaw_rad
  start_mode, initial_failed_motor -- 'nominal', or 'emergency_landing' with the failed motor
                               (the paper's case studies start already in emergency mode)
  fault                     -- motor (1..4), effectiveness (0..1), onset_time_s,
                               detection_latency_s, annunciated (true, the default: the flight
                               software is told after detection_latency_s; false: nobody
                               tells it, only the failure detector can find it) (null fault:
                               omit the key)
  landing                   -- point_m, trajectory (plan | case_a | case_b | case_c),
                               duration_s (0 = shortest), hold_s, case_c_bulge_direction
  limits                    -- max_speed_mps, max_acceleration_mps2, max_tilt_rad, thrust_margin
  controller                -- emergency_law (paper | momentum), and gain overrides under
                               `birotor` / `nominal`
  mode_manager              -- touchdown_*, disarm_delay_s, ... overrides
  success                   -- landing_tolerance_m, max_touchdown_speed_mps
  record                    -- topics ('all' or a list), compression (none | zstd | lz4)
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
import copy
from dataclasses import dataclass, field
import math
import os
from pathlib import Path
import re
from typing import Any

import yaml

from birotor_control.params import EmergencyLaw


class ScenarioError(ValueError):
    """A scenario file that cannot run; the message names the key."""


_NUMBER = (int, float)
_VECTOR3 = 'vector3'
_ANY = object()

# key -> type spec: a type, a tuple of types, a set of allowed strings, 'vector3', a nested
# schema dict, or _ANY (validated by the node).
SCHEMA: dict[str, Any] = {
    'name': str,
    'description': str,
    'vehicle_file': str,
    'duration_s': _NUMBER,
    'lockstep': bool,
    'real_time_factor': _NUMBER,
    'seed': int,
    'physics': {
        'physics_dt_s': _NUMBER, 'control_period_s': _NUMBER,
        'gyroscopic_model': {'paper', 'consistent'}, 'motor_time_constant_s': _NUMBER,
        'motor_rate_limit_rad_s2': _NUMBER, 'ground_enabled': bool, 'ground_height_m': _NUMBER,
        'command_delay_periods': int, 'air_drag_coefficients_n_s_m': _VECTOR3,
    },
    'wind': {'velocity_mps': _VECTOR3, 'gust_std_mps': _VECTOR3,
             'gust_time_constant_s': _NUMBER},
    'mismatch': {f'{name}_factor': _NUMBER for name in (
        'mass', 'inertia', 'arm_length', 'thrust_coefficient', 'drag_torque_coefficient',
        'rotor_inertia')},
    'noise': _ANY,
    'initial': {
        'position_m': _VECTOR3, 'velocity_mps': _VECTOR3, 'roll_rad': _NUMBER,
        'pitch_rad': _NUMBER, 'yaw_rad': _NUMBER, 'angular_velocity_rad_s': _VECTOR3,
        'rotor_speeds_rad_s': _ANY,
    },
    'mission': {
        'waypoints_m': list, 'segment_duration_s': _NUMBER, 'dwell_s': _NUMBER,
        'yaw_rad': _NUMBER,
    },
    'start_mode': {'nominal', 'emergency_landing'},
    'initial_failed_motor': int,
    'fault': {
        'motor': int, 'effectiveness': _NUMBER, 'onset_time_s': _NUMBER,
        'detection_latency_s': _NUMBER, 'annunciated': bool,
    },
    'landing': {
        'point_m': _VECTOR3, 'trajectory': {'plan', 'case_a', 'case_b', 'case_c'},
        'duration_s': _NUMBER, 'hold_s': _NUMBER, 'case_c_bulge_direction': _VECTOR3,
        'case_c_points_m': list,
    },
    'limits': {
        'max_speed_mps': _NUMBER, 'max_acceleration_mps2': _NUMBER, 'max_tilt_rad': _NUMBER,
        'thrust_margin': _NUMBER,
    },
    'controller': {'emergency_law': {law.value for law in EmergencyLaw}, 'birotor': dict,
                   'nominal': dict, 'momentum': dict},
    'mode_manager': dict,
    'success': {'landing_tolerance_m': _NUMBER, 'max_touchdown_speed_mps': _NUMBER},
    'record': {'topics': _ANY, 'compression': {'none', 'zstd', 'lz4'}},
}

NOISE_PRESETS = {
    'none': dict(position_variance_m2=0.0, velocity_variance_m2_s2=0.0,
                 orientation_variance_rad2=0.0, angular_velocity_variance_rad2_s2=0.0),
    # The paper's case B (Sec. IV-B): position 49e-6, velocity 25e-4, orientation 3e-4,
    # angular velocity 2.7e-3 (variances).
    'paper_case_b': dict(position_variance_m2=49e-6, velocity_variance_m2_s2=25e-4,
                         orientation_variance_rad2=3e-4,
                         angular_velocity_variance_rad2_s2=2.7e-3),
}

NODES = ('mode_manager', 'planner', 'controller', 'simulator')
# physics keys whose simulator parameter is an integer
_INTEGER_PHYSICS = frozenset({'command_delay_periods'})

# mismatch.<name>_factor -> the simulator's vehicle parameter it scales
MISMATCH_PARAMETERS = {'mass': 'mass_kg', 'inertia': 'inertia_kg_m2',
                       'arm_length': 'arm_length_m', 'thrust_coefficient': 'thrust_coefficient',
                       'drag_torque_coefficient': 'drag_torque_coefficient',
                       'rotor_inertia': 'rotor_inertia_kg_m2'}


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: its raw mapping and the parameters of each node."""

    name: str
    path: Path
    data: dict
    duration_s: float
    lockstep: bool
    landing_point_m: tuple[float, float, float]
    landing_tolerance_m: float
    max_touchdown_speed_mps: float
    record_topics: tuple[str, ...]
    record_compression: str
    node_parameters: dict[str, dict[str, Any]] = field(default_factory=dict)
    vehicle_file: Path | None = None


def _check(key: str, value: Any, spec: Any) -> None:
    if spec is _ANY:
        return
    if isinstance(spec, dict):
        if not isinstance(value, Mapping):
            raise ScenarioError(f'{key}: must be a mapping, got {type(value).__name__}')
        for sub, sub_value in value.items():
            if sub not in spec:
                raise ScenarioError(f'{key}.{sub}: unknown key (known: {", ".join(spec)})')
            _check(f'{key}.{sub}', sub_value, spec[sub])
        return
    if isinstance(spec, set):
        if value not in spec:
            raise ScenarioError(f'{key}: {value!r} is not one of {", ".join(sorted(spec))}')
        return
    if spec == _VECTOR3:
        if not (isinstance(value, list) and len(value) == 3
                and all(isinstance(v, _NUMBER) and not isinstance(v, bool) for v in value)):
            raise ScenarioError(f'{key}: must be a list of 3 numbers, got {value!r}')
        if not all(math.isfinite(v) for v in value):
            raise ScenarioError(f'{key}: must be finite, got {value!r}')
        return
    types = spec if isinstance(spec, tuple) else (spec,)
    if isinstance(value, bool) and bool not in types:
        raise ScenarioError(f'{key}: must be a number, got {value!r}')
    if not isinstance(value, types):
        names = ' or '.join(t.__name__ for t in types)
        raise ScenarioError(f'{key}: must be {names}, got {value!r}')
    if isinstance(value, float) and not math.isfinite(value):
        raise ScenarioError(f'{key}: must be finite, got {value!r}')


class _UniqueKeyLoader(yaml.SafeLoader):
    """yaml.SafeLoader that refuses a key given twice in one mapping (PyYAML keeps the last)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: dict[Any, Any] = {}
        for key_node, _value in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise ScenarioError(
                    f'{key}: given twice in one mapping (lines {seen[key].start_mark.line + 1} '
                    f'and {key_node.start_mark.line + 1})')
            seen[key] = key_node
        return super().construct_mapping(node, deep=deep)


def _read_yaml(path: Path) -> Any:
    """The YAML document of a UTF-8 file; ScenarioError for bad bytes, bad YAML, a repeated key."""
    try:
        text = path.read_bytes().decode('utf-8')
    except OSError as error:
        raise ScenarioError(f'cannot read scenario {path}: {error}') from None
    except UnicodeDecodeError as error:
        raise ScenarioError(f'{path}: not UTF-8 text (byte {error.start}: '
                            f'{error.object[error.start:error.start + 1]!r})') from None
    try:
        return yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 (a SafeLoader)
    except ScenarioError as error:
        raise ScenarioError(f'{path}: {error}') from None
    except yaml.YAMLError as error:
        raise ScenarioError(f'{path}: not valid YAML: {error}') from None


def _node_parameter_names() -> dict[str, frozenset[str]]:
    """Names a scenario may override: the controller's gain groups, the mode manager's table.

    From the nodes' own ROS-free tables, so that a name is never written twice.
    """
    from birotor_control.controller_parameters import PARAMETERS as CONTROLLER
    from birotor_control.mode_manager_parameters import PARAMETERS as MODE_MANAGER

    def group(prefix: str) -> frozenset[str]:
        return frozenset(p.name[len(prefix) + 1:] for p in CONTROLLER
                         if p.name.startswith(prefix + '.'))
    return {'controller.birotor': group('birotor'), 'controller.nominal': group('nominal'),
            'controller.momentum': group('momentum'),
            'mode_manager': frozenset(p.name for p in MODE_MANAGER)}


def _check_overrides(data: Mapping[str, Any]) -> None:
    """ScenarioError naming an override no node declares (rclpy would ignore it silently)."""
    given = {'mode_manager': data.get('mode_manager', {})}
    for group in ('birotor', 'nominal', 'momentum'):
        given[f'controller.{group}'] = data.get('controller', {}).get(group, {})
    if not any(given.values()):
        return
    known = _node_parameter_names()
    for section, overrides in given.items():
        for key in overrides:
            if key not in known[section]:
                raise ScenarioError(f'{section}.{key}: unknown key (known: '
                                    f'{", ".join(sorted(known[section]))})')


def _floats(values: Iterable[float]) -> list[float]:
    return [float(v) for v in values]


def repo_root() -> Path:
    """The repository root: $BIROTOR_ROOT (set by ros_ws/env.sh) or the working directory."""
    return Path(os.environ.get('BIROTOR_ROOT', os.getcwd())).resolve()


#: Where shipped scenarios are found by name: the repository's folders, then the installed
#: copies in the birotor_tools share (ros2 run from any directory).
SCENARIO_FOLDERS = ('ros_ws/scenarios', 'ros_ws/scenarios/studies')


def _installed_share(package: str) -> Path | None:
    """The share directory of an installed ament package, None without the ament index."""
    try:
        from ament_index_python.packages import (
            PackageNotFoundError,
            get_package_share_directory,
        )
    except ImportError:
        return None
    try:
        return Path(get_package_share_directory(package))
    except PackageNotFoundError:
        return None


def find_scenario(name_or_path: str | Path, repo_root: str | Path) -> Path:
    """The file of a scenario given by path, or by the name of a shipped one.

    A path that exists is taken as it is. A bare name (``demo_inflight_failure``, with or
    without ``.yaml``) is looked up in the repository's scenario folders, then in the
    installed birotor_tools share. ScenarioError lists where it looked.
    """
    path = Path(name_or_path)
    if path.is_file() or len(path.parts) > 1:
        return path
    file_name = path.name if path.suffix == '.yaml' else f'{path.name}.yaml'
    candidates = [Path(repo_root) / folder / file_name for folder in SCENARIO_FOLDERS]
    share = _installed_share('birotor_tools')
    if share is not None:
        candidates += [share / 'scenarios' / file_name, share / 'scenarios' / 'studies'
                       / file_name]
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise ScenarioError(f'no scenario {str(name_or_path)!r}: not a file, and not in '
                        + ', '.join(str(c.parent) for c in candidates))


def resolve_package_file(relative: str, repo_root: Path) -> Path:
    """A file named relative to the repository root (``birotor_sim/config/pelican.yaml``).

    Found in the repository first; else, when its first component is an installed package,
    in that package's share (``<share>/config/pelican.yaml``), so that shipped scenarios run
    from any directory.
    """
    path = repo_root / relative
    parts = Path(relative).parts
    if path.is_file() or len(parts) < 2:
        return path
    share = _installed_share(parts[0])
    if share is not None and (share.joinpath(*parts[1:])).is_file():
        return share.joinpath(*parts[1:])
    return path


def load_scenario(path: str | Path, repo_root: str | Path) -> Scenario:
    """Read and validate a scenario file (a path or a shipped scenario's name).

    ScenarioError names the offending key.
    """
    path = find_scenario(path, repo_root)
    data = _read_yaml(path)
    if not isinstance(data, dict):
        raise ScenarioError(f'{path}: a scenario is a mapping of keys')
    try:
        return build_scenario(data, path, Path(repo_root))
    except ScenarioError as error:
        raise ScenarioError(f'{path}: {error}') from None


def build_scenario(data: dict, path: Path, repo_root: Path) -> Scenario:
    """Validate a scenario mapping and derive the node parameters."""
    _check('scenario', data, SCHEMA)
    _check_overrides(data)
    for required in ('name', 'duration_s'):
        if required not in data:
            raise ScenarioError(f'{required}: missing (required)')
    name = data['name']
    if not re.fullmatch(r'[A-Za-z0-9_-]+', name):
        raise ScenarioError(f'name: {name!r} may hold only letters, digits, - and _')
    duration = float(data['duration_s'])
    if not 0.0 < duration <= 1e5:
        raise ScenarioError(f'duration_s: {duration} is not in (0, 1e5]')

    physics = dict(data.get('physics', {}))
    period = float(physics.get('control_period_s', 0.01))
    seed = int(data.get('seed', 0))
    if not 0 <= seed < 2**31:
        raise ScenarioError(f'seed: {seed} is not in [0, 2^31)')
    lockstep = bool(data.get('lockstep', True))

    sim: dict[str, Any] = {'lockstep': lockstep, 'end_time_s': duration, 'seed': seed,
                           'real_time_factor': float(data.get('real_time_factor', 1.0))}
    for key, value in physics.items():
        sim[key] = value if isinstance(value, (bool, str)) or key in _INTEGER_PHYSICS else (
            _floats(value) if isinstance(value, list) else float(value))
    wind = dict(data.get('wind', {}))
    for key, value in wind.items():
        sim[f'wind.{key}'] = _floats(value) if isinstance(value, list) else float(value)
    if 'gust_time_constant_s' in wind and not float(wind['gust_time_constant_s']) > 0.0:
        raise ScenarioError(f"wind.gust_time_constant_s: {wind['gust_time_constant_s']} must "
                            'be > 0')
    for key in ('gust_std_mps',):
        if key in wind and min(wind[key]) < 0.0:
            raise ScenarioError(f'wind.{key}: {wind[key]} must be >= 0')
    drag = physics.get('air_drag_coefficients_n_s_m', [0.0, 0.0, 0.0])
    if min(drag) < 0.0:
        raise ScenarioError(f'physics.air_drag_coefficients_n_s_m: {drag} must be >= 0')
    windy = any(v != 0.0 for k in ('velocity_mps', 'gust_std_mps') for v in wind.get(k, ()))
    if windy and not any(drag):
        raise ScenarioError('wind: has no effect without air friction: give '
                            'physics.air_drag_coefficients_n_s_m')
    noise = data.get('noise', 'none')
    if isinstance(noise, str):
        if noise not in NOISE_PRESETS:
            raise ScenarioError(f'noise: {noise!r} is not one of {", ".join(NOISE_PRESETS)}'
                                ' or a mapping of variances')
        noise = NOISE_PRESETS[noise]
    _check('noise', noise, {k: _NUMBER for k in NOISE_PRESETS['none']})
    for key, value in noise.items():
        sim[f'noise.{key}'] = float(value)
    initial = dict(data.get('initial', {}))
    rotor_speeds = initial.pop('rotor_speeds_rad_s', None)
    for key, value in initial.items():
        sim[f'initial.{key}'] = _floats(value) if isinstance(value, list) else float(value)
    if rotor_speeds is not None and rotor_speeds != 'hover':
        if not (isinstance(rotor_speeds, list) and len(rotor_speeds) == 4):
            raise ScenarioError("initial.rotor_speeds_rad_s: 4 numbers or 'hover'")
        sim['initial.rotor_speeds_rad_s'] = _floats(rotor_speeds)
    hover_speeds = rotor_speeds == 'hover'

    start_mode = data.get('start_mode', 'nominal')
    mode_manager: dict[str, Any] = {'control_period_s': period, 'start_mode': start_mode}
    if start_mode == 'emergency_landing':
        motor = data.get('initial_failed_motor')
        if motor not in (1, 2, 3, 4):
            raise ScenarioError('initial_failed_motor: 1..4 required with start_mode '
                                'emergency_landing')
        mode_manager['initial_failed_motor'] = motor
    elif 'initial_failed_motor' in data:
        raise ScenarioError('initial_failed_motor: only with start_mode emergency_landing')
    fault = data.get('fault')
    if fault is not None:
        for required in ('motor', 'effectiveness', 'onset_time_s'):
            if required not in fault:
                raise ScenarioError(f'fault.{required}: missing')
        if fault['motor'] not in (1, 2, 3, 4):
            raise ScenarioError(f"fault.motor: {fault['motor']} is not a motor (1..4)")
        if not 0.0 <= float(fault['effectiveness']) <= 1.0:
            raise ScenarioError(f"fault.effectiveness: {fault['effectiveness']} not in [0, 1]")
        if not 0.0 <= float(fault['onset_time_s']) < duration:
            raise ScenarioError(f"fault.onset_time_s: {fault['onset_time_s']} is not within "
                                f'the run [0, {duration})')
        mode_manager.update({
            'faults.motors': [int(fault['motor'])],
            'faults.effectiveness': [float(fault['effectiveness'])],
            'faults.onset_time_s': [float(fault['onset_time_s'])],
            'detection_latency_s': float(fault.get('detection_latency_s', period)),
            'faults_annunciated': bool(fault.get('annunciated', True))})
    mode_manager.update(_detector_parameters(noise, physics, lockstep))
    ground = float(physics.get('ground_height_m', 0.0))
    mode_manager['ground_height_m'] = ground
    for key, value in dict(data.get('mode_manager', {})).items():
        mode_manager[key] = value

    planner: dict[str, Any] = {'control_period_s': period}
    mission = dict(data.get('mission', {}))
    if 'waypoints_m' in mission:
        waypoints = mission.pop('waypoints_m')
        if not waypoints or not all(isinstance(w, list) and len(w) == 3 for w in waypoints):
            raise ScenarioError('mission.waypoints_m: a list of [x, y, z] waypoints')
        planner['mission.waypoints'] = [float(v) for w in waypoints for v in w]
    for key, value in mission.items():
        planner[f'mission.{key}'] = float(value)
    landing = dict(data.get('landing', {}))
    landing_point = tuple(_floats(landing.get('point_m', [0.0, 0.0, ground])))
    planner['landing.point_m'] = list(landing_point)
    for key, value in landing.items():
        if key != 'point_m':
            if key == 'case_c_points_m':
                value = [v for point in value for v in point]
            planner[f'landing.{key}'] = _floats(value) if isinstance(value, list) else (
                value if isinstance(value, str) else float(value))
    for key, value in dict(data.get('limits', {})).items():
        planner[f'limits.{key}'] = float(value)

    controller_section = dict(data.get('controller', {}))
    # In lock-step a late setpoint or mode is waited for (up to 3 s of wall time, under the
    # simulator's 5 s lock-step timeout) instead of replaced by the latest one, which would
    # make the run differ from its replay. The late inputs once seen on loaded CI runs were
    # not late but missing (the mode manager skipped a heartbeat, fixed in
    # mode_manager_node._on_timer); the margin stays for a really slow machine.
    controller: dict[str, Any] = {'control_period_s': period,
                                  'input_sync': 'exact' if lockstep else 'latest',
                                  'input_sync_timeout_s': 3.0}
    if 'emergency_law' in controller_section:
        controller['emergency_law'] = controller_section['emergency_law']
    for group in ('birotor', 'nominal', 'momentum'):
        for key, value in dict(controller_section.get(group, {})).items():
            controller[f'{group}.{key}'] = _floats(value) if isinstance(value, list) else value
    if hover_speeds:
        sim['initial.rotor_speeds_rad_s'] = 'hover'  # resolved against the vehicle file

    vehicle_file = resolve_package_file(
        data.get('vehicle_file', 'birotor_sim/config/pelican.yaml'), repo_root)
    if not vehicle_file.is_file():
        raise ScenarioError(f'vehicle_file: {vehicle_file} does not exist')
    mismatch = dict(data.get('mismatch', {}))
    if mismatch:
        vehicle = vehicle_parameters(vehicle_file)
        for key, factor in mismatch.items():
            if not 0.0 < float(factor) <= 10.0:
                raise ScenarioError(f'mismatch.{key}: {factor} is not in (0, 10]')
            parameter = MISMATCH_PARAMETERS[key.removesuffix('_factor')]
            if parameter not in vehicle:
                raise ScenarioError(f'mismatch.{key}: the vehicle file has no {parameter}')
            value = vehicle[parameter]
            sim[f'vehicle.{parameter}'] = ([float(v) * float(factor) for v in value]
                                           if isinstance(value, list)
                                           else float(value) * factor)

    success = dict(data.get('success', {}))
    record = dict(data.get('record', {}))
    topics = record.get('topics', 'all')
    if topics != 'all' and not (isinstance(topics, list)
                                and all(isinstance(t, str) for t in topics)):
        raise ScenarioError("record.topics: 'all' or a list of topic names")
    return Scenario(
        name=name, path=path, data=data, duration_s=duration, lockstep=lockstep,
        landing_point_m=landing_point,  # type: ignore[arg-type]
        landing_tolerance_m=float(success.get('landing_tolerance_m', 0.1)),
        max_touchdown_speed_mps=float(success.get('max_touchdown_speed_mps', 0.5)),
        record_topics=() if topics == 'all' else tuple(topics),
        record_compression=record.get('compression', 'none'),
        node_parameters={'simulator': sim, 'mode_manager': mode_manager, 'planner': planner,
                         'controller': controller},
        vehicle_file=vehicle_file)


def _detector_parameters(noise: Mapping[str, float], physics: Mapping[str, Any],
                         lockstep: bool) -> dict[str, Any]:
    """The failure detector's design values that follow from the scenario.

    Its noise sigmas are the odometry's (the variances of `noise`), its rotor lag and
    gyroscopic term those of the vehicle the flight software is built for (`physics`); in
    lock-step it waits for each step's command (deterministic).
    """
    return {
        'detector.rate_noise_sigma_rad_s': math.sqrt(
            float(noise.get('angular_velocity_variance_rad2_s2', 0.0))),
        'detector.velocity_noise_sigma_mps': math.sqrt(
            float(noise.get('velocity_variance_m2_s2', 0.0))),
        'detector.motor_time_constant_s': float(physics.get('motor_time_constant_s', 0.0)),
        'detector.gyroscopic_model': physics.get('gyroscopic_model', 'paper'),
        'command_sync': 'exact' if lockstep else 'latest'}


# Vehicle files read so far, by (path, modification time, size): a process that flies many
# scenarios in-process (a campaign) parses each once.
_VEHICLE_FILES: dict[tuple[str, int, int], dict[str, Any]] = {}


def vehicle_parameters(vehicle_file: Path) -> dict[str, Any]:
    """The `vehicle.*` mapping of a ROS 2 params file (for hover speeds and checks)."""
    stat = vehicle_file.stat()
    key = (str(vehicle_file), stat.st_mtime_ns, stat.st_size)
    if key not in _VEHICLE_FILES:
        data = yaml.load(vehicle_file.read_text(),
                         Loader=getattr(yaml, 'CSafeLoader', yaml.SafeLoader))
        try:
            _VEHICLE_FILES[key] = dict(data['/**']['ros__parameters']['vehicle'])
        except (KeyError, TypeError):
            raise ScenarioError(f'vehicle_file: {vehicle_file} has no /**: ros__parameters: '
                                'vehicle: section') from None
    return copy.deepcopy(_VEHICLE_FILES[key])


def resolve_hover(scenario: Scenario) -> None:
    """Replace initial rotor speeds 'hover' by the four-rotor hover speed of the vehicle."""
    sim = scenario.node_parameters['simulator']
    if sim.get('initial.rotor_speeds_rad_s') != 'hover':
        return
    vehicle = vehicle_parameters(scenario.vehicle_file)
    thrust = float(vehicle['mass_kg']) * float(vehicle['gravity_mps2'])
    rotors = 4 if scenario.data.get('start_mode', 'nominal') == 'nominal' else 2
    speed = math.sqrt(thrust / (rotors * float(vehicle['thrust_coefficient'])))
    if rotors == 4:
        sim['initial.rotor_speeds_rad_s'] = [speed] * 4
    else:
        off = {1: (0, 2), 3: (0, 2), 2: (1, 3), 4: (1, 3)}[scenario.data['initial_failed_motor']]
        sim['initial.rotor_speeds_rad_s'] = [0.0 if i in off else speed for i in range(4)]


def write_params_file(path: Path, node: str, parameters: Mapping[str, Any]) -> None:
    """A ROS 2 params file for one node (what the launcher passes with --params-file)."""
    path.write_text(yaml.safe_dump({node: {'ros__parameters': dict(parameters)}},
                                   sort_keys=True))
