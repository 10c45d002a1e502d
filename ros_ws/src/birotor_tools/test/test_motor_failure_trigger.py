"""A propeller broken by hand in a running graph, unannounced: the detector finds it.

The launcher flies a hover with no scheduled fault (separate processes, DDS, lock-step paced
at 2x real time so that a command typed by hand lands mid-flight), and the test runs the
README's one-line command (``ros2 topic pub --once /motor_failure/motor_number ...``,
through the project's ros2 shim) once the hover is under way. Nobody tells the flight
software: the mode manager's failure detector must name motor 2 from the odometry and the
commanded speeds, switch to the birotor law, and the vehicle must land. The fault's onset
is the simulator's own record of the trigger (``fault/triggered``), so the latency and the
false-alarm count of the summary are scored against what really happened.
"""

from __future__ import annotations

from pathlib import Path
import re
import shlex
import subprocess
import sys

from test_scenarios_e2e import _env, _launcher_command, _summary
import yaml

from birotor_node_kit.processes import reset_signals_in_child
from birotor_tools.bag_reader import BagReader

ROOT = Path(__file__).resolve().parents[4]
TRIGGER_AFTER_S = 1.0  # sim time of hover before the command is typed
LATENCY_REQUIREMENT_S = 0.030  # a complete loss detected within 30 ms


def readme_trigger_command() -> list[str]:
    """The README's one-line command that breaks propeller 2, as argv (it must be there)."""
    text = (ROOT / 'README.md').read_text()
    lines = [line.strip() for line in text.splitlines()
             if line.strip().startswith('ros2 topic pub --once /motor_failure/motor_number')]
    assert lines, 'README.md shows no command that breaks a propeller by hand'
    argv = shlex.split(lines[0])
    assert argv[-1] == '{data: 2}', argv
    return argv


def _hover_scenario(tmp_path: Path) -> Path:
    """The main demo's vehicle and laws, hovering at 1.5 m, no fault, nothing announced."""
    data = yaml.safe_load((ROOT / 'ros_ws/scenarios/demo_inflight_failure.yaml').read_text())
    data.pop('fault')
    data.pop('limits')  # the planner's default limits: a 3.3 s landing from 1.5 m
    data.update(name='motor_failure_trigger', duration_s=30.0,
                mission={'waypoints_m': [[0.0, 0.0, 1.5]]},
                mode_manager={'faults_annunciated': False})
    path = tmp_path / 'motor_failure_trigger.yaml'
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_readme_trigger_mid_flight_is_detected_and_landed(tmp_path):
    command = readme_trigger_command()
    bags = tmp_path / 'bags'
    launcher = subprocess.Popen(
        _launcher_command(_hover_scenario(tmp_path), bags, '--real-time-factor', '2'),
        env=_env(), cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        preexec_fn=reset_signals_in_child)
    seen = []
    try:
        for line in launcher.stdout:  # a progress line per second of wall time
            seen.append(line)
            progress = re.match(r'\s*t = +([\d.]+) s +mode (\w+)', line)
            if progress and float(progress.group(1)) >= TRIGGER_AFTER_S:
                assert progress.group(2) == 'NOMINAL', line
                break
        else:
            raise AssertionError('the run ended before the hover:\n' + ''.join(seen[-40:]))
        # `ros2` is the shim on this install (docs/ros2_on_pip.md): the same argv after it
        typed = subprocess.run([sys.executable, '-m', 'birotor_tools.ros2_shim', *command[1:]],
                               env=_env(), capture_output=True, text=True, timeout=60.0,
                               cwd=ROOT)
        assert typed.returncode == 0, typed.stdout + typed.stderr
        out = ''.join(seen) + launcher.communicate(timeout=120.0)[0]
    finally:
        if launcher.poll() is None:
            launcher.kill()
            launcher.wait()
    assert launcher.returncode == 0, out[-3000:]
    summary = _summary(bags)
    (run_dir,) = [p for p in bags.iterdir() if p.is_dir()]
    sim_log = (run_dir / 'logs' / 'simulator.log').read_text()
    lost = re.search(r'motor 2 propeller lost at t = ([\d.]+) s \(motor_failure/motor_number, '
                     r'unannounced\)', sim_log)
    assert lost, sim_log[-2000:]
    onset_s = float(lost.group(1))
    assert onset_s >= TRIGGER_AFTER_S  # mid-flight, in the hover
    # the summary's fault is the simulator's record of the trigger (fault/triggered)
    assert abs(summary['fault_time_s'] - onset_s) < 1e-6, (summary['fault_time_s'], onset_s)
    # nobody announced it: no fault/injected, the mode manager's detector decided
    recorded = BagReader(run_dir).topics()
    assert '/fault/injected' not in recorded or recorded['/fault/injected'].message_count == 0
    assert recorded['/fault/triggered'].message_count == 1
    assert summary['detector_acting'] is True
    assert summary['detected_motor'] == 2 and summary['detector_decision'] == 'FAILURE'
    assert summary['false_alarms'] == 0
    assert 0.0 < summary['detection_latency_s'] <= LATENCY_REQUIREMENT_S, summary
    modes = [(m['mode'], m['reason'], m['detail']) for m in summary['mode_transitions']]
    assert [m for m, _r, _d in modes][:5] == ['NOMINAL', 'FAILURE_DETECTED', 'RECOVERY',
                                              'EMERGENCY_LANDING', 'LANDED'], modes
    assert 'failure detected by the residual detector: motor 2' in modes[1][2], modes[1]
    assert summary['landed'] is True and summary['landed_within_tolerance'] is True, summary
    assert summary['landing_error_m'] <= 0.1 and summary['touchdown_speed_mps'] <= 0.3
