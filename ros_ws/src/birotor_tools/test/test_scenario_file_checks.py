"""Scenario files that must be refused with a clear error naming what is wrong (no ROS graph).

Bytes that are not UTF-8, a key given twice in one mapping, and overrides of the controller's
gain groups or the mode manager that no node declares (rclpy would ignore them silently and
the run would fly the defaults).
"""

from pathlib import Path

import pytest

from birotor_tools.scenario import ScenarioError, load_scenario

ROOT = Path(__file__).resolve().parents[4]
DEMO = ROOT / 'ros_ws' / 'scenarios' / 'demo_inflight_failure.yaml'


def _scenario(tmp_path: Path, text: str) -> Path:
    path = tmp_path / 'scenario.yaml'
    path.write_text(text)
    return path


def test_a_file_that_is_not_utf8_is_refused_naming_the_byte(tmp_path):
    path = tmp_path / 'latin1.yaml'
    path.write_bytes(DEMO.read_bytes().replace(b'propeller lost', b'h\xe9lice perdue'))
    with pytest.raises(ScenarioError, match=r'not UTF-8 text \(byte \d+'):
        load_scenario(path, ROOT)


def test_a_key_given_twice_is_refused_naming_it(tmp_path):
    text = DEMO.read_text().replace('  onset_time_s: 7.0\n',
                                    '  onset_time_s: 7.0\n  onset_time_s: 3.0\n')
    with pytest.raises(ScenarioError, match=r'onset_time_s: given twice in one mapping'):
        load_scenario(_scenario(tmp_path, text), ROOT)


def test_a_key_given_twice_at_the_top_is_refused(tmp_path):
    text = DEMO.read_text() + 'seed: 8\n'
    with pytest.raises(ScenarioError, match=r'seed: given twice'):
        load_scenario(_scenario(tmp_path, text), ROOT)


@pytest.mark.parametrize(('section', 'named'), [
    ('controller:\n  birotor:\n    k_nonexistent: 3.0\n', 'controller.birotor.k_nonexistent'),
    ('controller:\n  nominal:\n    position_gainn: 3.0\n', 'controller.nominal.position_gainn'),
    ('controller:\n  momentum:\n    k_p_xyy: 3.0\n', 'controller.momentum.k_p_xyy'),
    ('mode_manager:\n  disarm_delay: 2.0\n', 'mode_manager.disarm_delay'),
])
def test_an_override_no_node_declares_is_refused_naming_it(tmp_path, section, named):
    text = DEMO.read_text().replace('controller:\n  emergency_law: momentum\n', section)
    with pytest.raises(ScenarioError, match=named.replace('.', r'\.') + ': unknown key'):
        load_scenario(_scenario(tmp_path, text), ROOT)


def test_known_overrides_pass(tmp_path):
    text = DEMO.read_text().replace(
        'controller:\n  emergency_law: momentum\n',
        'controller:\n  emergency_law: momentum\n  birotor:\n    k_pz: 20.0\n  momentum:\n'
        '    k_p_xy: 1.0\nmode_manager:\n  disarm_delay_s: 2.0\n  stamp_max_lead_s: 0.3\n')
    scenario = load_scenario(_scenario(tmp_path, text), ROOT)
    assert scenario.node_parameters['controller']['birotor.k_pz'] == 20.0
    assert scenario.node_parameters['mode_manager']['disarm_delay_s'] == 2.0
