"""Fault injection against the tools, through the real graph (separate processes, DDS).

Each test does to the launcher or the recorder what a crash or a careless user does, and
asserts what must hold then: no node left running, the domain free, a clear log line, the bag
readable by the standard readers (mcap's own and rosbags), and where a flight goes on, a
landing. Each graph run costs about 10 s of wall time here, so the runs are few and short.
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

from birotor_node_kit.processes import reset_signals_in_child
from birotor_testing import RecorderProcess, RosTestNode, ensure_test_environment
from birotor_tools.start_gate import DOMAIN_SETTLE_S, domain_occupants

ROOT = Path(__file__).resolve().parents[4]
CASE_A = ROOT / 'ros_ws/scenarios/paper_case_a.yaml'


def _env() -> dict[str, str]:
    ensure_test_environment()
    return {**os.environ, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
            'BIROTOR_ROOT': str(ROOT), 'PYTHONUNBUFFERED': '1'}


def _start_launcher(bags: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, '-m', 'birotor_tools.launcher', str(CASE_A), '--bags', str(bags),
         '--no-report', *extra], env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True, cwd=ROOT, preexec_fn=reset_signals_in_child)


def _processes_of(marker: str) -> list[tuple[int, str]]:
    """(pid, command line) of every process whose command line names ``marker``."""
    found = []
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            command = (entry / 'cmdline').read_bytes().replace(b'\0', b' ').decode(
                errors='replace')
        except OSError:
            continue
        if marker in command:
            found.append((int(entry.name), command))
    return found


def _wait_until(condition, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            pytest.fail(f'timed out after {timeout_s:g} s waiting for {what}')
        time.sleep(0.1)


def _wait_for_flight(bags: Path, launcher: subprocess.Popen, timeout_s: float = 90.0) -> Path:
    """The run directory, once its simulator steps."""
    def flying() -> bool:
        assert launcher.poll() is None, launcher.communicate()
        logs = list(bags.glob('*/logs/simulator.log'))
        return bool(logs) and 'simulation started' in logs[0].read_text(errors='replace')
    _wait_until(flying, timeout_s, 'the simulation to start')
    return next(p for p in bags.iterdir() if p.is_dir())


def _kill_leftovers(marker: str) -> None:
    for pid, _command in _processes_of(marker):
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def _assert_domain_free() -> None:
    """Nothing of a run is seen on this domain by a participant that joins now."""
    with RosTestNode('domain_probe') as ros:
        deadline = time.monotonic() + DOMAIN_SETTLE_S + 1.0
        while time.monotonic() < deadline:
            ros.executor.spin_once(timeout_sec=0.05)
            occupants = domain_occupants(ros.node)
            assert not occupants, occupants


def _read_with_standard_readers(bag: Path) -> int:
    """Every message of the bag through mcap's make_reader and rosbags; metadata.yaml's
    counts match both. Returns the message count."""
    from mcap.reader import make_reader
    from rosbags.rosbag2 import Reader
    import yaml
    (mcap_path,) = bag.glob('*.mcap')
    with open(mcap_path, 'rb') as f:
        reader = make_reader(f)
        by_topic: dict[str, int] = {}
        for _schema, channel, _message in reader.iter_messages():
            by_topic[channel.topic] = by_topic.get(channel.topic, 0) + 1
    with Reader(bag) as rosbags_reader:
        rosbags_count = sum(1 for _ in rosbags_reader.messages())
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    total = sum(by_topic.values())
    assert meta['message_count'] == total == rosbags_count
    listed = {t['topic_metadata']['name']: t['message_count']
              for t in meta['topics_with_message_count']}
    assert {k: v for k, v in listed.items() if v} == by_topic
    return total


def test_sigkill_of_the_launcher_takes_every_node_with_it(tmp_path):
    # The launcher gets no chance to stop its nodes: the kernel's death signal (lifeline.py)
    # must. The recorder ends on it as on Ctrl-C, so the bag is complete too.
    launcher = _start_launcher(tmp_path)
    marker = str(tmp_path)
    try:
        run_dir = _wait_for_flight(tmp_path, launcher)
        nodes = [pid for pid, _ in _processes_of(marker) if pid != launcher.pid]
        assert len(nodes) == 5, _processes_of(marker)
        time.sleep(1.0)  # in flight
        launcher.kill()
        launcher.wait(10.0)
        _wait_until(lambda: not _processes_of(marker), 15.0,
                    f'the nodes to end with the launcher: {_processes_of(marker)}')
    finally:
        if launcher.poll() is None:
            launcher.kill()
        _kill_leftovers(marker)
    _assert_domain_free()
    assert _read_with_standard_readers(run_dir) > 100


def test_a_second_launcher_on_a_busy_domain_refuses_before_starting_a_node(tmp_path):
    # Started 1.5 s after the first: it must refuse before it starts any node, and the first
    # run must not notice (it lands).
    first = _start_launcher(tmp_path / 'first')
    try:
        time.sleep(1.5)
        second = _start_launcher(tmp_path / 'second')
        _, second_err = second.communicate(timeout=60.0)
        first_out, first_err = first.communicate(timeout=180.0)
    finally:
        for process in (first,):
            if process.poll() is None:
                process.kill()
        _kill_leftovers(str(tmp_path))
    assert second.returncode == 2, second_err
    domain = os.environ['ROS_DOMAIN_ID']
    assert f'launcher: FAILED: ROS_DOMAIN_ID={domain} is in use by another graph (' in \
        second_err
    assert 'no node of this run was started' in second_err
    assert 'Traceback' not in second_err, second_err
    assert not list((tmp_path / 'second').glob('*/logs/*')), 'the second launcher started nodes'
    assert first.returncode == 0, first_out[-2000:] + first_err[-2000:]
    summary = json.loads(next((tmp_path / 'first').glob('*/summary.json')).read_text())
    assert summary['landed_within_tolerance'] is True
    assert summary['messages_dropped'] == 0


def test_a_recorder_killed_mid_run_leaves_a_bag_that_recovers(tmp_path):
    # kill -9 of the recorder: the run fails with one clear line (the launcher stops every
    # node), the bag is cut mid-chunk, metadata.yaml is current as of the last chunk, and
    # bag_recover rewrites it into a bag every standard reader reads whole.
    from birotor_tools.bag_reader import BagReader
    launcher = _start_launcher(tmp_path)
    marker = str(tmp_path)
    try:
        run_dir = _wait_for_flight(tmp_path, launcher)
        time.sleep(2.0)
        (recorder,) = [pid for pid, command in _processes_of(marker)
                       if 'birotor_tools/record ' in command]
        os.kill(recorder, signal.SIGKILL)
        _, stderr = launcher.communicate(timeout=60.0)
    finally:
        if launcher.poll() is None:
            launcher.kill()
        _kill_leftovers(marker)
    assert launcher.returncode == 2
    failures = [line for line in stderr.splitlines() if line.startswith('launcher: FAILED')]
    assert failures == ['launcher: FAILED: recorder exited early with code -9'], stderr
    assert stderr.count('--- recorder (exit -9), last lines of') == 1, stderr
    assert not _processes_of(marker)
    (mcap_path,) = run_dir.glob('*.mcap')
    from mcap.reader import make_reader
    with open(mcap_path, 'rb') as f, pytest.raises(Exception):  # noqa: B017, PT011
        list(make_reader(f).iter_messages())  # what a crash leaves: refused as it stands
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        readable = sum(1 for _ in BagReader(str(run_dir)).iter_raw())
    import yaml
    meta = yaml.safe_load((run_dir / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['message_count'] == readable  # current as of the last complete chunk
    recovered = subprocess.run(
        [sys.executable, '-m', 'birotor_tools.bag_recover', str(run_dir)], env=_env(),
        capture_output=True, text=True, timeout=120)
    assert recovered.returncode == 0, recovered.stderr
    assert f'{readable} messages' in recovered.stdout
    assert _read_with_standard_readers(run_dir) == readable


@pytest.fixture
def small_disk(tmp_path):
    """A 1 MB tmpfs (needs root: mount(8)); unmounted afterwards."""
    mount_point = tmp_path / 'small_disk'
    mount_point.mkdir()
    mounted = subprocess.run(['mount', '-t', 'tmpfs', '-o', 'size=1m', 'tmpfs',
                              str(mount_point)], capture_output=True, text=True)
    if mounted.returncode != 0:
        pytest.skip(f'a full disk needs a small tmpfs, and mount refused: {mounted.stderr}')
    yield mount_point
    subprocess.run(['umount', '-l', str(mount_point)], check=False)


def test_a_full_disk_stops_the_recorder_with_one_line_and_the_bag_recovers(small_disk,
                                                                           tmp_path):
    from std_msgs.msg import Float64MultiArray

    bag = small_disk / 'full'
    with RosTestNode('disk_filler') as ros:
        publisher = ros.node.create_publisher(Float64MultiArray, '/filler', 100)
        with RecorderProcess(str(bag), ['/filler'], env=_env()) as recorder:
            assert recorder.wait_started(30.0)
            deadline = time.monotonic() + 60.0
            while recorder.running() and time.monotonic() < deadline:
                publisher.publish(Float64MultiArray(data=[float(i) for i in range(64)]))
                ros.executor.spin_once(timeout_sec=0.0005)
            result = recorder.stop()
    assert result.returncode == 1, result.stderr
    errors = [line for line in result.stderr.splitlines() if not line.startswith('[INFO]')]
    assert len(errors) == 1 and errors[0].startswith(f'record: error: {bag}: cannot write '
                                                     '(No space left on device)'), errors
    assert 'Traceback' not in result.stderr
    # what was written is readable; a copy elsewhere (this disk is full) is a complete bag
    recovered = subprocess.run(
        [sys.executable, '-m', 'birotor_tools.bag_recover', str(bag), '-o',
         str(tmp_path / 'recovered')], env=_env(), capture_output=True, text=True, timeout=120)
    assert recovered.returncode == 0, recovered.stderr
    assert _read_with_standard_readers(tmp_path / 'recovered') > 100


def test_a_fault_injected_by_hand_through_the_service_lands_the_vehicle(tmp_path):
    # The README's `ros2 service call /inject_fault ...`, pasted while a run hovers: the
    # propeller is lost, the mode manager detects it and the vehicle lands as a birotor.
    import yaml
    data = yaml.safe_load((ROOT / 'ros_ws/scenarios/demo_inflight_failure.yaml').read_text())
    for key in ('fault', 'mission'):
        del data[key]  # hover, no scheduled fault
    data.update(name='hover_until_a_fault', duration_s=90.0)
    scenario = tmp_path / 'hover_until_a_fault.yaml'
    scenario.write_text(yaml.safe_dump(data))
    bags = tmp_path / 'bags'
    launcher = subprocess.Popen(
        [sys.executable, '-m', 'birotor_tools.launcher', str(scenario), '--bags', str(bags),
         '--no-report'], env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True, cwd=ROOT, preexec_fn=reset_signals_in_child)
    try:
        run_dir = _wait_for_flight(bags, launcher)
        called = subprocess.run(
            [sys.executable, '-m', 'birotor_tools.ros2_shim', 'service', 'call',
             '/inject_fault', 'birotor_msgs/srv/InjectFault',
             '{motor: 2, effectiveness: 0.0, delay: 0.0}'], env=_env(), capture_output=True,
            text=True, timeout=60)
        stdout, stderr = launcher.communicate(timeout=180.0)
    finally:
        if launcher.poll() is None:
            launcher.kill()
        _kill_leftovers(str(tmp_path))
    assert called.returncode == 0, called.stderr
    assert 'InjectFault_Response(accepted=True' in called.stdout, called.stdout
    assert launcher.returncode == 0, stdout[-2000:] + stderr[-2000:]
    log = (run_dir / 'logs' / 'mode_manager.log').read_text()
    assert 'inject_fault(motor 2, effectiveness 0, delay 0 s)' in log
    assert 'EMERGENCY_LANDING' in log and 'DISARMED' in log
    summary = json.loads((run_dir / 'summary.json').read_text())
    assert summary['landed_within_tolerance'] is True
    assert summary['touchdown_speed_mps'] <= 0.3
    assert summary['sim_time_s'] < 89.0  # ended by the landing, not by the duration
    assert not _processes_of(str(tmp_path))
    assert _read_with_standard_readers(run_dir) > 1000
