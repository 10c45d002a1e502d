"""The in-process engine flies every shipped scenario as the graph does.

For each scenario file (ros_ws/scenarios/*.yaml and studies/) one run through the launcher
(separate processes, DDS, lock-step, the recorder's bag) and one through
birotor_tools.engine.run_scenario: every deterministic flight metric of the two summaries
agrees to 1e-9 (the landing, the touchdown, tilt and roll, tracking and hold errors,
saturation, the mode transitions with their times and details, the verdict). Left out: what
depends on when the launcher stops the processes after the flight (the recorded sim time and
message counts) and the wall-clock numbers. The landing error is measured to the last
recorded setpoint; where the flight ends before its trajectory does (a crash), that setpoint
still moves when the launcher stops the graph, so the landing error is compared only where
the last setpoint is the trajectory's end.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest

from birotor_node_kit.processes import reset_signals_in_child
from birotor_tools.engine import run_scenario
from birotor_tools.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[4]
SCENARIOS = sorted((ROOT / 'ros_ws' / 'scenarios').glob('*.yaml')) + sorted(
    (ROOT / 'ros_ws' / 'scenarios' / 'studies').glob('*.yaml'))
# The flight metrics of summary.json that a lock-step run repeats exactly.
DETERMINISTIC = (
    'landed', 'landing_error_m', 'landing_error_3d_m', 'touchdown_speed_mps',
    'touchdown_vertical_speed_mps', 'touchdown_horizontal_speed_mps', 'touchdown_tilt_deg',
    'max_tilt_deg', 'max_abs_roll_deg', 'rms_tracking_error_m', 'max_tracking_error_m',
    'tracking_window', 'rms_hold_error_m', 'max_hold_error_m', 'saturation_fraction',
    'fault_time_s', 'detection_time_s', 'landing_time_s', 'final_mode', 'mode_transitions',
    'landed_within_tolerance', 'landing_tolerance_m')
TOLERANCE = 1e-9


def _graph_summary(scenario: Path, bags: Path) -> dict:
    env = {**os.environ, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
           'BIROTOR_ROOT': str(ROOT)}
    env.setdefault('ROS_DOMAIN_ID', '90')
    result = subprocess.run(
        [sys.executable, '-m', 'birotor_tools.launcher', str(scenario), '--bags', str(bags),
         '--no-report'], env=env, capture_output=True, text=True, timeout=300.0, cwd=ROOT,
        preexec_fn=reset_signals_in_child)
    assert result.returncode in (0, 1), result.stdout[-3000:] + result.stderr[-3000:]
    (run_dir,) = [p for p in bags.iterdir() if p.is_dir()]
    return json.loads((run_dir / 'summary.json').read_text())


def differences(graph, engine, key: str = '') -> list[str]:
    """Where two summary values differ: numbers by more than TOLERANCE, anything else at all
    (lists and mappings entry by entry)."""
    if isinstance(graph, dict) and isinstance(engine, dict):
        return [d for k in sorted(set(graph) | set(engine))
                for d in differences(graph.get(k), engine.get(k), f'{key}.{k}')]
    if isinstance(graph, list) and isinstance(engine, list):
        if len(graph) != len(engine):
            return [f'{key}: {len(graph)} entries in the graph, {len(engine)} in the engine']
        return [d for i, (g, e) in enumerate(zip(graph, engine, strict=True))
                for d in differences(g, e, f'{key}[{i}]')]
    numbers = (int, float)
    if isinstance(graph, numbers) and isinstance(engine, numbers) and not isinstance(
            graph, bool) and not isinstance(engine, bool):
        if math.isclose(graph, engine, rel_tol=0.0, abs_tol=TOLERANCE):
            return []
    elif type(graph) is type(engine) and graph == engine:
        return []
    return [f'{key}: graph {graph!r}, engine {engine!r}']


def test_differences_see_what_differs():
    assert differences({'a': 1.0, 'b': [1, {'t': 2.0}]}, {'a': 1.0 + 1e-12,
                                                         'b': [1, {'t': 2.0}]}) == []
    assert differences({'a': 1.0}, {'a': 1.0 + 1e-6}) == ['.a: graph 1.0, engine 1.000001']
    assert differences({'m': [{'t': 1.0}]}, {'m': []}) == [
        '.m: 1 entries in the graph, 0 in the engine']
    assert differences({'x': None}, {'x': 0.0}) == ['.x: graph None, engine 0.0']
    assert differences({'x': True}, {'x': 1}) == ['.x: graph True, engine 1']


@pytest.mark.parametrize('scenario', SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_engine_agrees_with_the_graph(scenario, tmp_path):
    graph = _graph_summary(scenario, tmp_path)
    run = run_scenario(load_scenario(scenario, ROOT), keep_run_data=True)
    engine = run.summary
    assert engine['landed'] is not None and engine['mode_transitions']
    keys = DETERMINISTIC
    final_setpoint, trajectory_end = run.run_data.setpoint['position'][-1], run.run_data.path[-1]
    if not np.allclose(final_setpoint, trajectory_end, rtol=0.0, atol=1e-12):
        # after a crash the setpoint still moves until the run is cut
        keys = tuple(k for k in DETERMINISTIC if not k.startswith('landing_error'))
    found = differences({k: graph.get(k) for k in keys}, {k: engine.get(k) for k in keys})
    assert not found, '\n'.join(found)
