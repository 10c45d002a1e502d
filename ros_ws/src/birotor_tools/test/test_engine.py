"""The in-process engine (engine.py): parameters, the run's end, its data, the CLI; no ROS.

Its agreement with the graph on every shipped scenario is test_engine_agreement.py.
"""

from __future__ import annotations

import json
from pathlib import Path
import subprocess
import sys

import pytest
import yaml

from birotor_node_kit.parameters import ParameterError
from birotor_tools import metrics
from birotor_tools.engine import node_values, run_scenario
from birotor_tools.launcher import main as launcher_main
from birotor_tools.scenario import ScenarioError, build_scenario, load_scenario

ROOT = Path(__file__).resolve().parents[4]
DEMO = ROOT / 'ros_ws/scenarios/demo_inflight_failure.yaml'


def _demo(**changes):
    data = yaml.safe_load(DEMO.read_text())
    data.update(changes)
    return build_scenario(data, Path('demo.yaml'), ROOT)


def test_the_engine_imports_no_ros():
    code = ('import sys, birotor_tools.engine, birotor_tools.paper_cases; '
            "print(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('rclpy', 'rcl_interfaces', 'nav_msgs', 'builtin_interfaces', 'birotor_msgs', "
            "'std_msgs', 'rosidl_runtime_py')))")
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == '[]'


def test_each_node_gets_its_table_resolved_with_the_vehicle_file():
    values = node_values(load_scenario(DEMO, ROOT))
    assert set(values) == {'simulator', 'mode_manager', 'planner', 'controller'}
    assert values['simulator']['vehicle.friction_coefficients'] == [0.0, 0.0, 0.07]
    assert 'vehicle.friction_coefficients' not in values['controller']  # not declared there
    assert values['controller']['emergency_law'] == 'momentum'
    assert values['mode_manager']['faults.onset_time_s'] == [7.0]
    assert values['simulator']['initial.rotor_speeds_rad_s'][0] > 400.0  # 'hover' resolved


def test_an_unknown_or_bad_node_parameter_is_refused_with_its_node_and_name():
    with pytest.raises(ScenarioError, match=r'controller\.birotor\.k_zz: unknown key'):
        _demo(controller={'birotor': {'k_zz': 1.0}})  # the scenario file already refuses it
    scenario = _demo()
    scenario.node_parameters['controller']['birotor.k_zz'] = 1.0
    with pytest.raises(ParameterError, match=r"controller: unknown parameter\(s\) "
                       r"'birotor.k_zz'"):
        run_scenario(scenario)
    with pytest.raises(ParameterError, match="mode_manager: parameter 'disarm_delay_s' = "
                       '99.0 is out of range'):
        run_scenario(_demo(mode_manager={'disarm_delay_s': 99.0}))


def test_the_main_demo_lands_and_the_run_ends_where_the_launcher_ends_it():
    run = run_scenario(load_scenario(DEMO, ROOT), keep_run_data=True)
    summary = run.summary
    assert summary['landed_within_tolerance'] is True
    assert summary['landing_error_m'] < 0.01 and summary['touchdown_speed_mps'] < 0.1
    assert [m['mode'] for m in summary['mode_transitions']] == [
        'NOMINAL', 'FAILURE_DETECTED', 'RECOVERY', 'EMERGENCY_LANDING', 'LANDED', 'DISARMED']
    disarmed = summary['mode_transitions'][-1]['t']
    assert run.sim_time_s == pytest.approx(disarmed + 1.0)  # 1 s of sim time after DISARMED
    # unannounced: the detector decides on the odometry of 7.02 s, the switch applies two
    # periods (the lookahead) later
    assert summary['fault_time_s'] == 7.0 and summary['detection_time_s'] == pytest.approx(7.04)
    assert summary['detection_latency_s'] == pytest.approx(0.02)
    assert summary['detected_motor'] == 2 and summary['false_alarms'] == 0
    data = run.run_data
    assert data.odom_topic == metrics.TOPIC_ODOM_TRUTH
    steps = len(data.odom['t'])
    assert len(data.controller['t']) == steps == round(run.sim_time_s / 0.01) + 1
    assert data.path.shape[1] == 3 and run.trace['angular_velocity_rad_s'].shape == (steps, 3)
    assert run.trace['law_refusals'] == []
    # the summary is compute_summary of the run data, as the launcher's is of its bag
    assert metrics.compute_summary(data)['rms_tracking_error_m'] == \
        summary['rms_tracking_error_m']


def test_the_same_scenario_gives_the_same_summary():
    first = run_scenario(load_scenario(DEMO, ROOT)).summary
    second = run_scenario(load_scenario(DEMO, ROOT)).summary
    for key in ('wall_time_s', 'real_time_factor'):
        first.pop(key), second.pop(key)
    assert first == second


def test_the_duration_ends_a_run_that_does_not_disarm():
    run = run_scenario(_demo(duration_s=5.0, fault={'motor': 2, 'effectiveness': 0.0,
                                                    'onset_time_s': 4.0}))
    assert run.sim_time_s == pytest.approx(5.0)
    assert run.summary['final_mode'] == 'EMERGENCY_LANDING' and not run.summary['landed']


def test_in_process_cli_writes_the_summary(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv('BIROTOR_ROOT', str(ROOT))
    code = launcher_main([str(DEMO), '--in-process', '--no-report', '--bags', str(tmp_path)])
    assert code == 0
    (run_dir,) = tmp_path.iterdir()
    summary = json.loads((run_dir / 'summary.json').read_text())
    assert summary['landed_within_tolerance'] is True and summary['engine'] == 'in_process'
    assert 'LANDED within tolerance' in capsys.readouterr().out
