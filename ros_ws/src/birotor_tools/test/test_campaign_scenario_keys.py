"""Scenario keys campaigns vary: mismatch, wind, air friction, the onset state (no ROS).

Each is checked where the graph and the engine both read it: the simulator's parameters,
resolved against the simulator's own table and turned into the core's objects.
"""

from pathlib import Path

import pytest
import yaml

from birotor_node_kit.parameters import resolve_parameters
from birotor_sim.sim_parameters import PARAMETERS, simulation_from_parameters
from birotor_tools.scenario import (
    ScenarioError,
    build_scenario,
    resolve_hover,
    vehicle_parameters,
)

ROOT = Path(__file__).resolve().parents[4]
DEMO = ROOT / 'ros_ws' / 'scenarios' / 'demo_inflight_failure.yaml'


def _demo(**changes) -> dict:
    data = yaml.safe_load(DEMO.read_text())
    for key, value in changes.items():
        section, _, sub = key.partition('__')
        if sub:
            data.setdefault(section, {})[sub] = value
        else:
            data[section] = value
    return data


def _simulator_setup(data: dict):
    """What the simulator node (and the engine) build: vehicle file, then node parameters."""
    scenario = build_scenario(data, DEMO, ROOT)
    resolve_hover(scenario)
    values = {f'vehicle.{k}': v for k, v in vehicle_parameters(scenario.vehicle_file).items()}
    values.update(scenario.node_parameters['simulator'])
    return scenario, simulation_from_parameters(resolve_parameters(PARAMETERS, values))


def test_mismatch_scales_the_simulators_vehicle_only():
    factors = {'mass_factor': 1.1, 'inertia_factor': 0.8, 'arm_length_factor': 1.05,
               'thrust_coefficient_factor': 0.95, 'drag_torque_coefficient_factor': 1.2,
               'rotor_inertia_factor': 0.5}
    scenario, setup = _simulator_setup(_demo(mismatch=factors))
    assert scenario.name == 'demo_inflight_failure'
    nominal = vehicle_parameters(scenario.vehicle_file)
    truth = setup.vehicle
    assert truth.mass_kg == pytest.approx(1.1 * nominal['mass_kg'], rel=1e-12)
    assert truth.inertia_kg_m2 == pytest.approx([0.8 * v for v in nominal['inertia_kg_m2']])
    assert truth.arm_length_m == pytest.approx(1.05 * nominal['arm_length_m'])
    assert truth.thrust_coefficient == pytest.approx(0.95 * nominal['thrust_coefficient'])
    assert truth.drag_torque_coefficient == pytest.approx(
        1.2 * nominal['drag_torque_coefficient'])
    assert truth.rotor_inertia_kg_m2 == pytest.approx(0.5 * nominal['rotor_inertia_kg_m2'])
    # the controller keeps the vehicle file (its model): no vehicle override reaches it
    assert not any(k.startswith('vehicle.') for k in scenario.node_parameters['controller'])


def test_wind_and_air_friction_reach_the_simulators_config():
    data = _demo(wind={'velocity_mps': [2.0, -1.0, 0.0], 'gust_std_mps': [0.5, 0.5, 0.1],
                       'gust_time_constant_s': 2.0})
    data['physics']['air_drag_coefficients_n_s_m'] = [0.3, 0.3, 0.1]
    _scenario, setup = _simulator_setup(data)
    config = setup.config
    assert config.wind_velocity_mps == (2.0, -1.0, 0.0)
    assert config.wind_gust_std_mps == (0.5, 0.5, 0.1)
    assert config.wind_gust_time_constant_s == 2.0
    assert config.air_drag_coefficients_n_s_m == (0.3, 0.3, 0.1)
    assert config.seed == data['seed']  # the gusts' seed is the run's


def test_onset_state_is_the_initial_state_when_the_failure_starts_the_run():
    """Altitude, velocity, attitude and body rates at the failure: initial.* with the fault's
    onset at t = 0 (the base of the latency campaign); time in the mission: onset_time_s."""
    base = yaml.safe_load((ROOT / 'ros_ws' / 'campaigns' / 'bases' /
                           'failure_at_onset_state.yaml').read_text())
    base['initial'].update({'position_m': [0.0, 0.0, 2.5], 'velocity_mps': [1.0, 0.0, -0.3],
                            'roll_rad': 0.1, 'pitch_rad': -0.05,
                            'angular_velocity_rad_s': [0.2, 0.0, 0.5]})
    scenario, setup = _simulator_setup(base)
    initial = setup.initial
    assert initial.position_m == (0.0, 0.0, 2.5)
    assert initial.velocity_mps == (1.0, 0.0, -0.3)
    assert (initial.roll_rad, initial.pitch_rad) == (0.1, -0.05)
    assert initial.angular_velocity_rad_s == (0.2, 0.0, 0.5)
    assert scenario.node_parameters['mode_manager']['faults.onset_time_s'] == [0.0]


@pytest.mark.parametrize('changes, key', [
    ({'mismatch': {'mass_factor': 0.0}}, 'mismatch.mass_factor'),
    ({'mismatch': {'weight_factor': 1.1}}, 'mismatch.weight_factor'),
    ({'wind': {'velocity_mps': [1.0, 0.0, 0.0]}}, 'physics.air_drag_coefficients_n_s_m'),
    ({'wind': {'gust_time_constant_s': 0.0}}, 'wind.gust_time_constant_s'),
    ({'wind': {'gust_std_mps': [1.0, 0.0]}}, 'wind.gust_std_mps'),
])
def test_bad_keys_are_refused_naming_the_key(changes, key):
    with pytest.raises(ScenarioError, match=key.replace('.', r'\.')):
        build_scenario(_demo(**changes), DEMO, ROOT)


def test_the_engine_flies_the_mismatched_and_windy_plant():
    """2 s of the demo's hover: a heavier plant sags, a wind with air friction drifts it."""
    from birotor_tools.engine import run_scenario

    def fly(**changes):
        data = _demo(duration_s=2.0, **changes)
        del data['fault']
        scenario = build_scenario(data, DEMO, ROOT)
        resolve_hover(scenario)
        return run_scenario(scenario, keep_run_data=True).run_data.odom['position'][-1]

    nominal = fly()
    heavy = fly(mismatch={'mass_factor': 1.1})
    windy = fly(physics__air_drag_coefficients_n_s_m=[0.3, 0.3, 0.1],
                wind={'velocity_mps': [3.0, 0.0, 0.0]})
    assert heavy[2] < nominal[2] - 1e-3
    assert windy[0] > nominal[0] + 1e-3
