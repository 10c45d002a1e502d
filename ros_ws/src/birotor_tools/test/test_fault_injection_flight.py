"""Fault injection against the real graph: one bad message, a start order, a typo.

Every test runs the flight software as separate node processes over DDS (loopback, the run's
ROS_DOMAIN_ID) and asserts what a pilot would: the vehicle does not hit the ground or fly away
(altitude and touchdown speed from the simulator's ground truth), the node says what it
refused in one clear log line, and every process ends cleanly (exit code 0 after Ctrl-C, no
traceback), so nothing is left running on the domain.

* a single odometry stamped far in the future (100 s ahead of /clock; sec = 2^31-1, also with
  a NaN payload) must not move any node's time: the mode manager, controller and planner
  refuse it and the hover goes on;
* by hand, in the README's order and in real time, the simulator holds the vehicle until the
  flight software commands it, so the vehicle takes off to its hover point instead of falling
  from its initial height and being taken as landed;
* a misspelled parameter (in a scenario or in a node's params file) is an error naming it.
"""

from __future__ import annotations

import math
from pathlib import Path
import subprocess
import sys

from nav_msgs.msg import Odometry
import pytest
from std_msgs.msg import Float64MultiArray

from birotor_msgs.msg import FlightMode
from birotor_msgs_py import topics
from birotor_msgs_py.conversions import odometry_cdr
from birotor_msgs_py.node_support import reset_signals_in_child
from birotor_msgs_py.stamps import NS_PER_S, to_nanoseconds
from birotor_msgs_py.testing import NodeProcess, RosTestNode, child_environment

ROOT = Path(__file__).resolve().parents[4]
VEHICLE_FILE = ROOT / 'birotor_sim' / 'config' / 'pelican.yaml'
HOVER_Z_M = 1.5  # the planner's default mission: hover at (0, 0, 1.5)
FLIGHT_SOFTWARE = (('birotor_control', 'mode_manager'), ('birotor_planner', 'planner'),
                   ('birotor_control', 'controller'))
MAX_STAMP_SEC = 2**31 - 1


class Flight:
    """The test's view of a running graph: ground truth, flight modes, an odometry injector."""

    def __init__(self, processes: list[NodeProcess]) -> None:
        self.processes = processes
        self.ros = RosTestNode('fault_injection_test', after=processes)
        node = self.ros.node
        self.truth = self.ros.collect(Odometry, topics.ODOMETRY_GROUND_TRUTH, topics.QOS_STREAM)
        self.modes = self.ros.collect(FlightMode, topics.FLIGHT_MODE, topics.QOS_LATCHED_STREAM)
        self.injector = node.create_publisher(Odometry, topics.ODOMETRY, topics.QOS_STREAM)

    def sim_time_s(self) -> float:
        return to_nanoseconds(self.truth[-1].header.stamp) * 1e-9 if self.truth else -1.0

    def fly_until(self, t_s: float, timeout_s: float) -> None:
        self.ros.wait_for(lambda: self.sim_time_s() >= t_s, timeout_s,
                          f'sim time {t_s:g} s', self.processes)

    def altitudes_m(self, after_s: float = -1.0) -> list[float]:
        return [m.pose.pose.position.z for m in self.truth
                if to_nanoseconds(m.header.stamp) * 1e-9 >= after_s]

    def mode_names(self) -> set[str]:
        names = {v: k[len('MODE_'):] for k, v in vars(FlightMode).items()
                 if k.startswith('MODE_') and isinstance(v, int)}
        return {names.get(m.mode, str(m.mode)) for m in self.modes}

    def inject_odometry(self, sec: int, nanosec: int = 0, value: float = 1.5) -> None:
        """One measured odometry at (sec, nanosec), position (0, 0, value)."""
        self.ros.wait_for_subscribers(self.injector, 3, processes=self.processes)
        zero = (0.0, 0.0, 0.0)
        stamp_ns = sec * NS_PER_S + nanosec
        self.injector.publish(odometry_cdr(stamp_ns, (0.0, 0.0, value), zero,
                                           (1.0, 0.0, 0.0, 0.0), zero))

    def close(self) -> None:
        self.ros.close()


def _stop_all(processes: list[NodeProcess]) -> None:
    """Ctrl-C each process (reverse start order): each must exit 0 without a traceback."""
    codes = [process.stop() for process in reversed(processes)]
    for process, code in zip(reversed(processes), codes, strict=True):
        process.assert_exit(0, code)
        assert not process.running()


def _lockstep_graph() -> list[NodeProcess]:
    """The four nodes as the launcher runs a lock-step scenario (hover at 1.5 m)."""
    vehicle = ['--params-file', str(VEHICLE_FILE)]
    processes = [NodeProcess('birotor_sim', 'simulator', {
        'lockstep': True, 'wait_for_subscribers': 3, 'initial.position_m': [0.0, 0.0, 1.5],
        'end_time_s': 3.0}, vehicle)]
    for package, executable in FLIGHT_SOFTWARE:
        parameters = {'use_sim_time': True}
        if executable == 'controller':
            parameters.update(input_sync='exact', input_sync_timeout_s=3.0)
        processes.append(NodeProcess(package, executable, parameters,
                                     vehicle if executable == 'controller' else ()))
    return processes


@pytest.mark.parametrize(('sec', 'value'), [
    (100, 1.5), (MAX_STAMP_SEC, 1.5), (MAX_STAMP_SEC, math.nan)],
    ids=['100s_ahead', 'max_sec', 'max_sec_nan'])
def test_one_future_odometry_moves_no_node_time(sec, value):
    processes = _lockstep_graph()
    for process in processes:
        process.start()
    flight = None
    try:
        flight = Flight(processes)
        flight.fly_until(1.0, 30.0)
        now_s = flight.sim_time_s()
        flight.inject_odometry(int(now_s) + sec if sec == 100 else sec, value=value)
        flight.fly_until(2.5, 30.0)
        altitudes = flight.altitudes_m(after_s=now_s)
        assert flight.mode_names() == {'NOMINAL'}, flight.mode_names()
        assert min(altitudes) > HOVER_Z_M - 0.1 and max(altitudes) < HOVER_Z_M + 0.1
        for process in processes[1:]:
            assert 'refused' in process.stderr() + process.stdout(), process.output_tail()
    finally:
        if flight is not None:
            flight.close()
        _stop_all(processes)


def test_by_hand_in_the_readme_order_the_vehicle_is_not_dropped():
    """Real time, README order: simulator first, then the flight software, one by one."""
    simulator = NodeProcess('birotor_sim', 'simulator', {},
                            ['--params-file', str(VEHICLE_FILE)]).start()
    processes = [simulator]
    flight = None
    try:
        simulator.wait_for_output('ready:')
        for package, executable in FLIGHT_SOFTWARE:
            extra = ['--params-file', str(VEHICLE_FILE)] if executable == 'controller' else []
            processes.append(NodeProcess(package, executable, {'use_sim_time': True},
                                         extra).start())
            processes[-1].wait_for_output('ready:')
        flight = Flight(processes)
        flight.fly_until(0.0, 10.0)
        flight.fly_until(flight.sim_time_s() + 4.0, 30.0)  # 4 s with the flight software
        altitudes = flight.altitudes_m()
        output = simulator.stdout() + simulator.stderr()
        assert 'touchdown' not in output, simulator.output_tail()
        assert min(altitudes) > 0.9, f'fell to {min(altitudes):.2f} m'
        assert max(altitudes) < HOVER_Z_M + 0.2, f'climbed to {max(altitudes):.2f} m'
        assert abs(altitudes[-1] - HOVER_Z_M) < 0.1
        assert flight.mode_names() == {'NOMINAL'}, flight.mode_names()
    finally:
        if flight is not None:
            flight.close()
        _stop_all(processes)


def test_absurd_rotor_commands_are_clamped_and_said():
    simulator = NodeProcess('birotor_sim', 'simulator', {},
                            ['--params-file', str(VEHICLE_FILE)]).start()
    ros = None
    try:
        ros = RosTestNode('fault_injection_test', after=[simulator])
        command = ros.node.create_publisher(Float64MultiArray, topics.ROTOR_SPEEDS_COMMAND,
                                            topics.QOS_STREAM)
        ros.wait_for_subscribers(command, processes=[simulator])
        command.publish(Float64MultiArray(data=[1e300] * 4))
        ros.wait_for(lambda: 'clamped' in simulator.stderr(), 10.0, 'the clamp log line',
                     [simulator])
    finally:
        if ros is not None:
            ros.close()
        _stop_all([simulator])


# ---- a misspelled parameter is an error naming it -------------------------------------------
def _launch(scenario: Path, bags: Path) -> subprocess.CompletedProcess:
    env = child_environment({'BIROTOR_ROOT': str(ROOT)})
    return subprocess.run(
        [sys.executable, '-m', 'birotor_tools.launcher', str(scenario), '--bags', str(bags),
         '--no-report'], env=env, capture_output=True, text=True, timeout=120.0, cwd=ROOT,
        preexec_fn=reset_signals_in_child)


@pytest.mark.parametrize(('section', 'line', 'named'), [
    ('controller:', '  birotor:\n    k_nonexistent: 3.0\n', 'controller.birotor.k_nonexistent'),
    ('controller:', '  momentum:\n    rate_maxx_rad_s: 3.0\n', 'controller.momentum.rate_maxx'),
    ('mode_manager:', '  touchdown_heigth_m: 0.1\n', 'mode_manager.touchdown_heigth_m'),
])
def test_a_misspelled_scenario_parameter_refuses_the_run(tmp_path, section, line, named):
    text = (ROOT / 'ros_ws/scenarios/demo_inflight_failure.yaml').read_text()
    text = text.replace('duration_s: 30.0', 'duration_s: 8.0')
    if section in text:
        text = text.replace(f'{section}\n', f'{section}\n{line}', 1)
    else:
        text += f'{section}\n{line}'
    scenario = tmp_path / 'typo.yaml'
    scenario.write_text(text)
    result = _launch(scenario, tmp_path / 'bags')
    assert result.returncode == 2, result.stdout[-2000:] + result.stderr[-2000:]
    assert named in result.stderr
    assert not (tmp_path / 'bags').exists()  # refused before any node started


@pytest.mark.parametrize(('package', 'executable', 'parameters', 'named'), [
    ('birotor_control', 'controller', 'birotor:\n      k_nonexistent: 3.0',
     'birotor.k_nonexistent'),
    ('birotor_control', 'mode_manager', 'touchdown_heigth_m: 0.1', 'touchdown_heigth_m'),
    ('birotor_planner', 'planner', 'mission:\n      dwel_s: 1.0', 'mission.dwel_s'),
    ('birotor_sim', 'simulator', 'vehicle:\n      mass_kgg: 1.0', 'vehicle.mass_kgg'),
])
def test_an_unknown_parameter_in_a_params_file_stops_the_node(tmp_path, package, executable,
                                                              parameters, named):
    params = tmp_path / 'params.yaml'
    name = 'simulator' if executable == 'simulator' else executable
    params.write_text(f'{name}:\n  ros__parameters:\n    {parameters}\n')
    arguments = ['--params-file', str(VEHICLE_FILE), '--params-file', str(params)]
    with NodeProcess(package, executable, {'use_sim_time': executable != 'simulator'},
                     arguments) as process:
        code = process.wait_exit(20.0)
    process.assert_exit(2, code)
    assert named in process.stderr(), process.output_tail()
    assert 'unknown' in process.stderr()


def test_the_shipped_vehicle_file_is_accepted_by_every_node():
    """The vehicle file is shared (`/**`): a node that reads part of it is not refused."""
    for package, executable in (('birotor_sim', 'simulator'), *FLIGHT_SOFTWARE):
        with NodeProcess(package, executable, {'use_sim_time': executable != 'simulator'},
                         ['--params-file', str(VEHICLE_FILE)]) as process:
            process.wait_for_output('ready:', 30.0)
            code = process.stop()
        process.assert_exit(0, code)

