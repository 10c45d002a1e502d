"""End to end: every shipped scenario through the launcher (separate processes, DDS, lock-step).

Also: the same seed twice gives the same summary, a node killed mid-run makes the launcher
fail fast and leave nothing behind, and a scenario file with a typo is refused. The ROS domain
comes from the environment (`make test` sets one per run); discovery stays on loopback.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import pytest
import yaml

from birotor_node_kit.processes import reset_signals_in_child
from birotor_tools.cpu_latency import DEVICE
from birotor_tools.cpu_placement import plan_placement, recorder_batch_period_s, usable_cpus
from birotor_tools.scenario import ScenarioError, build_scenario, load_scenario

ROOT = Path(__file__).resolve().parents[4]
SCENARIOS = sorted((ROOT / 'ros_ws' / 'scenarios').glob('*.yaml'))
# Entries of summary.json that depend on the wall clock: the times, and the counts of what is
# recorded after the end of the flight until the launcher has stopped every process (it
# detects the end in wall time). Every flight metric must repeat exactly.
NON_DETERMINISTIC = {'wall_time_s', 'wall_phases_s', 'real_time_factor',
                     'stepping_real_time_factor',
                     'unclean_shutdown', 'messages_recorded', 'log_warnings',
                     'controller_samples', 'sim_time_s'}


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.setdefault('ROS_DOMAIN_ID', '90')
    env['BIROTOR_ROOT'] = str(ROOT)
    return env


def _launcher_command(scenario: Path, bags: Path, *extra: str) -> list[str]:
    return [sys.executable, '-m', 'birotor_tools.launcher', str(scenario), '--bags', str(bags),
            '--no-report', *extra]


def _launch(scenario: Path, bags: Path, *extra: str, timeout_s: float = 240.0,
            env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        _launcher_command(scenario, bags, *extra), env={**_env(), **(env or {})},
        capture_output=True, text=True, timeout=timeout_s, cwd=ROOT,
        preexec_fn=reset_signals_in_child)


def _summary(bags: Path) -> dict:
    (run_dir,) = [p for p in bags.iterdir() if p.is_dir()]
    return json.loads((run_dir / 'summary.json').read_text())


def _our_processes(marker: str) -> list[str]:
    out = subprocess.run(['pgrep', '-af', marker], capture_output=True, text=True).stdout
    return [line for line in out.splitlines() if 'pgrep' not in line]


# ---- scenario files (no ROS) --------------------------------------------------------------
def test_every_shipped_scenario_validates():
    assert len(SCENARIOS) >= 6
    for path in SCENARIOS:
        scenario = load_scenario(path, ROOT)
        assert scenario.name == path.stem


@pytest.mark.parametrize(('change', 'message'), [
    ({'fualt': {}}, 'fualt: unknown key'),
    ({'fault': {'motor': 2, 'effectiveness': 0.0, 'onsett_s': 1.0}}, 'fault.onsett_s'),
    ({'fault': {'motor': 7, 'effectiveness': 0.0, 'onset_time_s': 1.0}}, 'fault.motor'),
    ({'physics': {'gyroscopic_model': 'wrong'}}, 'physics.gyroscopic_model'),
    ({'initial': {'position_m': [0.0, 1.0]}}, 'initial.position_m'),
    ({'duration_s': 'long'}, 'duration_s'),
    ({'noise': 'loud'}, 'noise'),
])
def test_bad_scenarios_name_the_key(change, message):
    data = yaml.safe_load((ROOT / 'ros_ws/scenarios/demo_inflight_failure.yaml').read_text())
    data.update(change)
    with pytest.raises(ScenarioError, match=message.replace('.', r'\.')):
        build_scenario(data, Path('x.yaml'), ROOT)


def test_log_warnings_are_counted_per_node(tmp_path):
    from birotor_tools.run_summary import count_log_warnings
    (tmp_path / 'planner.log').write_text('[INFO] [1.0] [planner]: ready\n'
                                          '[WARN] [2.0] [planner]: no heartbeat\n'
                                          '[ERROR] [3.0] [planner]: bad\n')
    (tmp_path / 'controller.log').write_text('[INFO] [1.0] [controller]: ready\n')
    (tmp_path / 'simulator.log').write_text('[FATAL] lock-step: no rotor command\n')
    assert count_log_warnings(tmp_path) == {'planner': 2, 'simulator': 1}


def test_launcher_refuses_a_typo(tmp_path):
    text = (ROOT / 'ros_ws/scenarios/demo_inflight_failure.yaml').read_text()
    bad = tmp_path / 'typo.yaml'
    bad.write_text(text.replace('onset_time_s:', 'onset_tim_s:'))
    result = _launch(bad, tmp_path / 'bags', timeout_s=60.0)
    assert result.returncode == 2
    assert 'fault.onset_tim_s: unknown key' in result.stderr
    assert not (tmp_path / 'bags').exists()


# ---- the whole graph ----------------------------------------------------------------------
@pytest.mark.parametrize('scenario', SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_shipped_scenario_lands(scenario, tmp_path):
    result = _launch(scenario, tmp_path)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    summary = _summary(tmp_path)
    assert summary['landed'] is True
    assert summary['landed_within_tolerance'] is True
    loaded = load_scenario(scenario, ROOT)
    assert summary['landing_error_m'] <= loaded.landing_tolerance_m
    assert summary['messages_dropped'] == 0
    assert summary['messages_recorded'] > 1000
    fault = loaded.data.get('fault')
    if fault is not None and fault.get('annunciated') is False:
        # nobody told the flight software: its detector found the loss, in time, named right
        assert summary['detector_acting'] is True
        assert summary['detected_motor'] == fault['motor'], summary['detected_motor']
        assert summary['false_alarms'] == 0
        assert 0.0 < summary['detection_latency_s'] <= 0.030, summary['detection_latency_s']


def test_late_detection_recovers_before_the_landing(tmp_path):
    """Announced 50 ms late: RECOVERY between the switch and the landing, ended by RECOVERED,
    the landing planned after it, and the vehicle lands within tolerance."""
    scenario = ROOT / 'ros_ws/scenarios/demo_late_detection.yaml'
    result = _launch(scenario, tmp_path)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    summary = _summary(tmp_path)
    modes = [(m['mode'], m['reason']) for m in summary['mode_transitions']]
    assert [m for m, _r in modes][:5] == ['NOMINAL', 'FAILURE_DETECTED', 'RECOVERY',
                                          'EMERGENCY_LANDING', 'LANDED']
    assert modes[3][1] == 'RECOVERED'
    assert summary['landing_error_m'] <= 0.1 and summary['touchdown_speed_mps'] <= 0.3
    assert summary['max_tilt_deg'] < 60.0
    planner_log = next(tmp_path.glob('*/logs/planner.log')).read_text()
    assert 'recovery: holding' in planner_log and 'landing planned at t = ' in planner_log


def test_same_seed_same_summary(tmp_path):
    scenario = ROOT / 'ros_ws/scenarios/demo_inflight_failure.yaml'
    summaries = []
    for run in ('first', 'second'):
        result = _launch(scenario, tmp_path / run)
        assert result.returncode == 0, result.stderr[-2000:]
        summaries.append({k: v for k, v in _summary(tmp_path / run).items()
                          if k not in NON_DETERMINISTIC})
    assert summaries[0] == summaries[1]


DEMO = ROOT / 'ros_ws/scenarios/demo_inflight_failure.yaml'


def _flight_numbers(bags: Path) -> dict:
    return {k: v for k, v in _summary(bags).items()
            if k not in NON_DETERMINISTIC | {'process_layout', 'cpu_placement', 'cpu_latency'}}


@pytest.fixture(scope='module')
def default_demo_numbers(tmp_path_factory) -> dict:
    """The main demo as `make demo` flies it: separate processes, the static executor."""
    bags = tmp_path_factory.mktemp('default_demo')
    result = _launch(DEMO, bags)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    summary = _summary(bags)
    assert summary['process_layout'] == 'separate'
    phases = summary['wall_phases_s']  # start-up, stepping and shutdown fit in the wall time
    assert all(phases[k] > 0.0 for k in ('startup', 'stepping', 'shutdown')), phases
    assert sum(phases.values()) <= summary['wall_time_s'] + 1e-3, phases
    # --cpu-placement auto: pinned as planned on a 2-CPU machine, else left to the kernel;
    # either way every thread of every process ran where the plan says
    placement = summary['cpu_placement']
    planned = plan_placement('auto', usable_cpus(), 'separate')
    plan = planned.as_dict()['planned']
    assert placement['planned'] == plan
    assert placement['recorder_batch_period_s'] == recorder_batch_period_s(planned, 'separate')
    assert set(placement['applied']) == {'simulator', 'controller', 'mode_manager', 'planner',
                                         'recorder', 'launcher'}
    for name, cpus in placement['applied'].items():
        assert cpus == plan.get(name, sorted(usable_cpus())), name
    # the CPU latency request is opt-in: by default the device is left alone, and said so
    latency = summary['cpu_latency']
    assert latency['policy'] == 'none' and not latency['held'], latency
    assert f"launcher: CPU latency none: {latency['reason']}" in result.stdout
    return _flight_numbers(bags)


@pytest.mark.parametrize(('arguments', 'env', 'layout'), [
    ((), {'BIROTOR_EXECUTOR': 'rclpy'}, 'separate'),
    (('--compose',), {}, 'composed'),
    (('--cpu-placement', 'none'), {}, 'separate'),
    (('--cpu-latency', 'hold'), {}, 'separate'),
], ids=['rclpy-executor', 'composed-flight-software', 'no-cpu-placement', 'cpu-latency-held'])
def test_executor_and_process_layout_fly_the_same_numbers(default_demo_numbers, tmp_path,
                                                          arguments, env, layout):
    """rclpy's SingleThreadedExecutor in every process, the three flight-software nodes in
    one container process, no CPU pinning, or the wake-up latency request held: lock-step
    makes the flight independent of each."""
    result = _launch(DEMO, tmp_path, *arguments, env=env)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    assert _summary(tmp_path)['process_layout'] == layout
    if '--cpu-latency' in arguments:
        # hold, lock-step: the 0 us request is held exactly where the device can be opened
        # for writing (root on Linux), and the launcher said which
        latency = _summary(tmp_path)['cpu_latency']
        assert latency['policy'] == 'hold', latency
        assert latency['held'] == os.access(DEVICE, os.W_OK), latency
        assert f"launcher: CPU latency hold: {latency['reason']}" in result.stdout
    run_dir = next(p for p in tmp_path.iterdir() if p.is_dir())
    numbers = _flight_numbers(tmp_path)
    differing = sorted(k for k in set(numbers) | set(default_demo_numbers)
                       if numbers.get(k) != default_demo_numbers.get(k))
    warnings = [line for log in run_dir.glob('logs/*.log') for line in
                log.read_text(errors='replace').splitlines() if '[WARN]' in line]
    assert not differing, (f'differs from the default run: {differing}; '
                           f'warnings of this run: {warnings[:10]}')
    logs = {p.name for p in run_dir.glob('logs/*')}
    expected = {'flight_software.log'} if layout == 'composed' else {
        'mode_manager.log', 'planner.log', 'controller.log'}
    assert expected <= logs


def _start_launcher(scenario: Path, bags: Path) -> subprocess.Popen:
    """The launcher as a child with default signals (stdout and stderr piped), for tests
    that act on it while it runs."""
    return subprocess.Popen(
        _launcher_command(scenario, bags), env=_env(), stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True, cwd=ROOT, preexec_fn=reset_signals_in_child)


def test_killed_node_fails_the_run_fast(tmp_path):
    process = _start_launcher(ROOT / 'ros_ws/scenarios/paper_case_a.yaml', tmp_path)
    marker = str(tmp_path)
    try:
        deadline = time.monotonic() + 90.0
        controller = []
        while time.monotonic() < deadline:
            controller = [line for line in _our_processes(marker)
                          if 'lib/birotor_control/controller' in line]
            running = list(tmp_path.glob('*/logs/controller.log'))
            if controller and running and 'ready' in running[0].read_text():
                break
            time.sleep(0.2)
        assert controller, 'the controller never started'
        time.sleep(2.0)  # let it fly a little
        os.kill(int(controller[0].split()[0]), signal.SIGKILL)
        killed_at = time.monotonic()
        _, stderr = process.communicate(timeout=60.0)
        elapsed = time.monotonic() - killed_at
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode != 0
    assert 'controller exited early with code -9' in stderr
    assert stderr.count('last lines of') == 1, stderr  # the log's tail once, not twice
    assert elapsed < 20.0
    assert _our_processes(marker) == []


@pytest.mark.parametrize('when', ['start-up', 'flight', 'shutdown'])
def test_ctrl_c_stops_the_run_cleanly(when, tmp_path):
    # SIGINT to the launcher (what Ctrl-C sends), while the nodes start (a node may be inside
    # rclpy's import), in flight, or once the flight is over (while the nodes are stopped and
    # the summary written): exit code 2, one line that says so, no traceback printed, nothing
    # left running.
    process = _start_launcher(ROOT / 'ros_ws/scenarios/paper_case_a.yaml', tmp_path)
    marker = str(tmp_path)
    try:
        deadline = time.monotonic() + 90.0
        head = ''
        while time.monotonic() < deadline:
            logs = {p.name: p.read_text() for p in tmp_path.glob('*/logs/*.log')}
            if when == 'start-up' and 'controller.log' in logs:
                break
            if when == 'flight' and 'simulation started' in logs.get('simulator.log', ''):
                time.sleep(1.0)
                break
            if when == 'shutdown':
                head += process.stdout.readline()  # the stop begins with this line
                if 'launcher: CPU time per process' in head:
                    break
                continue
            time.sleep(0.05)
        else:
            pytest.fail(f'the run never reached its {when}')
        process.send_signal(signal.SIGINT)
        interrupted_at = time.monotonic()
        stdout, stderr = process.communicate(timeout=60.0)
        stdout = head + stdout
        elapsed = time.monotonic() - interrupted_at
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 2, f'{stdout}\n{stderr}'
    assert 'launcher: FAILED: interrupted (Ctrl-C)' in stderr
    assert 'Traceback' not in stderr, stderr
    if when != 'shutdown':  # there the nodes may have stopped already, and the summary be next
        assert 'launcher: stopped ' in stderr, stderr
    assert elapsed < 20.0
    assert _our_processes(marker) == []


def test_a_foreign_publisher_on_the_domain_refuses_the_run(tmp_path):
    # A node of another run (here: a second command publisher) on this ROS_DOMAIN_ID would mix
    # its messages with this run's; the launcher refuses before it starts any node.
    from std_msgs.msg import Float64MultiArray

    from birotor_msgs_py import topics
    from birotor_testing import RosTestNode
    with RosTestNode('foreign_controller') as ros:
        ros.node.create_publisher(Float64MultiArray, topics.ROTOR_SPEEDS_COMMAND,
                                  topics.QOS_STREAM)
        result = _launch(ROOT / 'ros_ws/scenarios/paper_case_a.yaml', tmp_path, timeout_s=90.0,
                         env={'ROS_DOMAIN_ID': os.environ['ROS_DOMAIN_ID']})
    assert result.returncode == 2, result.stdout[-2000:] + result.stderr[-2000:]
    assert (f"ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']} is in use by another graph (1 "
            'publisher on /rotor_speeds/command); no node of this run was started') in \
        result.stderr
    assert not list(tmp_path.glob('*/logs/*'))
    assert _our_processes(str(tmp_path)) == []


def test_paper_law_diverges_on_the_consistent_model_through_the_graph(tmp_path):
    """The stability finding, kept visible: the paper's law crashes on the consistent model."""
    scenario = ROOT / 'ros_ws/scenarios/studies/study_paper_law_on_consistent_model.yaml'
    result = _launch(scenario, tmp_path)
    assert result.returncode == 1, result.stdout[-2000:] + result.stderr[-2000:]
    summary = _summary(tmp_path)
    assert summary['landed_within_tolerance'] is False
    assert summary['max_tilt_deg'] > 60.0
    assert summary['touchdown_speed_mps'] > 1.0


def test_real_time_mode_lands(tmp_path):
    """--real-time: the simulator paces itself, the controller uses the latest inputs."""
    scenario = ROOT / 'ros_ws/scenarios/demo_inflight_failure.yaml'
    result = _launch(scenario, tmp_path, '--real-time', '--cpu-latency', 'hold')
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    summary = _summary(tmp_path)
    assert summary['landed_within_tolerance'] is True
    assert 0.8 < summary['stepping_real_time_factor'] < 1.2
    # the launcher says real time, and even with hold asks for no wake-up latency (polling
    # for 17 s of wall time would gain nothing)
    assert ', real time, ROS_DOMAIN_ID=' in result.stdout
    assert not summary['cpu_latency']['held']
    assert 'real time' in summary['cpu_latency']['reason']


# ---- the failure detector through the graph ------------------------------------------------
def test_unannounced_failure_found_by_the_detector_through_the_graph(tmp_path):
    """The main demo: nobody tells the flight software; the mode manager's detector, fed by
    odometry and the controller's stamped command over DDS, names motor 2 within 30 ms, the
    switch follows its lookahead later, and the vehicle lands."""
    result = _launch(DEMO, tmp_path)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    summary = _summary(tmp_path)
    assert summary['detector_acting'] is True
    assert summary['detected_motor'] == 2 and summary['detector_decision'] == 'FAILURE'
    assert 0.0 < summary['detection_latency_s'] <= 0.03
    assert summary['false_alarms'] == 0
    assert summary['switch_latency_s'] == pytest.approx(summary['detection_latency_s'] + 0.02,
                                                        abs=1e-6)
    assert summary['landed_within_tolerance'] is True
    detail = next(m['detail'] for m in summary['mode_transitions']
                  if m['mode'] == 'FAILURE_DETECTED')
    assert 'residual detector' in detail


def test_announced_failure_keeps_the_oracle_through_the_graph(tmp_path):
    """The paper's assumption: the oracle switches 10 ms after the onset. Its switch is
    time-based and decided a lookahead ahead, so the detector (NOMINAL flight only) never
    sees the fault's samples: it monitors, decides nothing, raises no alarm."""
    scenario = ROOT / 'ros_ws/scenarios/demo_inflight_failure_announced.yaml'
    result = _launch(scenario, tmp_path)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    summary = _summary(tmp_path)
    assert summary['detector_acting'] is False
    assert summary['switch_latency_s'] == pytest.approx(0.01, abs=1e-6)
    assert summary['detected_motor'] is None and summary['false_alarms'] == 0
