"""The failure detector's summary keys (metrics.detector_summary) and the scenario key
fault.annunciated (no ROS graph)."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from birotor_tools import metrics
from birotor_tools.scenario import ScenarioError, build_scenario

ROOT = Path(__file__).resolve().parents[4]


def _run(decisions, motors, decision_t, fault=None, acting=True, modes=()):
    n = len(decisions)
    run = metrics.RunData(fault=fault, modes=list(modes))
    run.detector = {'t': np.arange(n) * 0.01, 'decision': np.array(decisions),
                    'motor': np.array(motors), 'decision_t': np.array(decision_t, float),
                    'acting': np.full(n, acting), 'cause': np.zeros(n),
                    'candidate_motor': np.array(motors), 'effectiveness': np.ones(n),
                    'residual': np.zeros((n, 4)), 'loss_estimate': np.zeros((n, 4)),
                    'score': np.zeros((n, 4))}
    return run


def test_latency_motor_and_no_false_alarm():
    nan = float('nan')
    run = _run([2, 3, 5, 5], [0, 0, 2, 2], [nan, nan, 7.02, 7.02],
               fault={'t': 7.004, 'motor': 2, 'effectiveness': 0.0},
               modes=[(0.0, 0, 0, ''), (7.04, 1, 1, ''), (7.05, 2, 2, '')])
    s = metrics.detector_summary(run)
    assert s['detection_latency_s'] == pytest.approx(0.016)
    assert s['detected_motor'] == 2 and s['detector_decision'] == 'FAILURE'
    assert s['false_alarms'] == 0 and s['detector_acting'] is True
    assert s['switch_latency_s'] == pytest.approx(0.036)


def test_false_alarms_wrong_motor_and_no_fault():
    nan = float('nan')
    wrong = _run([2, 5, 5], [0, 4, 4], [nan, 7.02, 7.02],
                 fault={'t': 7.0, 'motor': 2, 'effectiveness': 0.0})
    assert metrics.detector_summary(wrong)['false_alarms'] == 1
    healthy = _run([2, 4, 4, 5], [0, 1, 1, 1], [nan, 3.0, 3.0, 3.5])
    s = metrics.detector_summary(healthy)
    assert s['false_alarms'] == 2  # a partial loss, then its escalation: both without a fault
    assert s['detection_latency_s'] is None and s['detected_motor'] == 1


def test_max_score_is_taken_while_running_and_before_the_fault():
    """The margin in fault-free flight: HEALTHY/SUSPECT samples before the onset only (not
    WAITING, not a latch, not after the propeller is gone)."""
    nan = float('nan')
    run = _run([1, 2, 3, 2, 5], [0, 0, 0, 0, 2], [nan, nan, nan, nan, 0.04],
               fault={'t': 0.025, 'motor': 2, 'effectiveness': 0.0})
    run.detector['score'] = np.array([[9.0, 0, 0, 0], [1.5, 0, 0, 0], [0, 4.2, nan, 0],
                                      [0, 20.0, 0, 0], [50.0, 0, 0, 0]])
    assert metrics.detector_summary(run)['detector_max_score'] == pytest.approx(4.2)
    run.fault = None  # fault-free: the whole run (the latch excluded)
    assert metrics.detector_summary(run)['detector_max_score'] == pytest.approx(20.0)


def test_without_the_detector_topic_the_keys_are_none():
    s = metrics.detector_summary(metrics.RunData())
    assert s['false_alarms'] is None and s['detected_motor'] is None
    assert s['detector_max_score'] is None


def _scenario(**fault):
    data = yaml.safe_load((ROOT / 'ros_ws/scenarios/demo_inflight_failure.yaml').read_text())
    data['fault'] = {'motor': 2, 'effectiveness': 0.0, 'onset_time_s': 7.0, **fault}
    return build_scenario(data, ROOT / 'x.yaml', ROOT).node_parameters['mode_manager']


def test_annunciated_key_and_detector_parameters():
    assert _scenario()['faults_annunciated'] is True
    params = _scenario(annunciated=False)
    assert params['faults_annunciated'] is False
    assert params['command_sync'] == 'exact'
    assert params['detector.gyroscopic_model'] == 'consistent'
    with pytest.raises(ScenarioError, match='fault.annunciated'):
        _scenario(annunciated='no')


def test_noise_sigmas_come_from_the_scenario_noise():
    data = yaml.safe_load((ROOT / 'ros_ws/scenarios/paper_case_b.yaml').read_text())
    params = build_scenario(data, ROOT / 'x.yaml', ROOT).node_parameters['mode_manager']
    assert params['detector.rate_noise_sigma_rad_s'] == pytest.approx(2.7e-3 ** 0.5)
    assert params['detector.velocity_noise_sigma_mps'] == pytest.approx(0.05)
