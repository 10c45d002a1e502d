"""Fault injection against the real graph: one bad message, a start order, a typo.

Every test runs the flight software as separate node processes over DDS (loopback, the run's
ROS_DOMAIN_ID) and asserts what a pilot would: the vehicle does not hit the ground or fly away
(altitude from the simulator's ground truth, no touchdown at all), the node says what it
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
from std_msgs.msg import Float64MultiArray

from birotor_msgs.msg import FlightMode
from birotor_msgs_py import topics
from birotor_msgs_py.conversions import odometry_cdr
from birotor_node_kit.processes import reset_signals_in_child
from birotor_node_kit.stamps import NS_PER_S, to_nanoseconds
from birotor_testing import NodeProcess, RosTestNode, child_environment

ROOT = Path(__file__).resolve().parents[4]
VEHICLE_FILE = ROOT / 'birotor_sim' / 'config' / 'pelican.yaml'
HOVER_Z_M = 1.5  # the planner's default mission: hover at (0, 0, 1.5)
FLIGHT_SOFTWARE = (('birotor_control', 'mode_manager'), ('birotor_planner', 'planner'),
                   ('birotor_control', 'controller'))
MAX_STAMP_SEC = 2**31 - 1
READY_TIMEOUT_S = 60.0


class Flight:
    """The test's view of a running graph: ground truth, flight modes, an odometry injector."""

    def __init__(self, processes: list[NodeProcess]) -> None:
        self.processes = processes
        for process in processes:  # a loaded machine may take a while to start a node
            process.wait_for_output('ready:', READY_TIMEOUT_S)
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
    """The four nodes as the launcher runs a lock-step scenario (hover at 1.5 m).

    Every node is given the shared vehicle file, as the composed launcher does: a node that
    reads only part of it (or none) must not refuse it as unknown parameters.
    """
    vehicle = ['--params-file', str(VEHICLE_FILE)]
    processes = [NodeProcess('birotor_sim', 'simulator', {
        'lockstep': True, 'wait_for_subscribers': 3, 'initial.position_m': [0.0, 0.0, 1.5],
        'end_time_s': 4.0}, vehicle)]
    for package, executable in FLIGHT_SOFTWARE:
        parameters = {'use_sim_time': True}
        if executable == 'controller':
            parameters.update(input_sync='exact', input_sync_timeout_s=3.0)
        processes.append(NodeProcess(package, executable, parameters, vehicle))
    return processes


def test_odometry_stamped_far_in_the_future_moves_no_node_time():
    """In hover, one odometry 100 s ahead of /clock, one at sec = 2^31-1, one at 2^31-1 with
    a NaN payload: each node refuses them (a log line), the hover goes on, nothing disarms."""
    processes = _lockstep_graph()
    for process in processes:
        process.start()
    flight = None
    try:
        flight = Flight(processes)
        flight.fly_until(1.0, 30.0)
        start_s = flight.sim_time_s()
        for t_s, sec, value in ((1.0, int(start_s) + 100, 1.5), (1.5, MAX_STAMP_SEC, 1.5),
                                (2.0, MAX_STAMP_SEC, math.nan)):
            flight.fly_until(t_s, 30.0)
            flight.inject_odometry(sec, value=value)
        flight.fly_until(3.5, 30.0)
        altitudes = flight.altitudes_m(after_s=start_s)
        assert flight.mode_names() == {'NOMINAL'}, flight.mode_names()
        assert min(altitudes) > HOVER_Z_M - 0.1 and max(altitudes) < HOVER_Z_M + 0.1
        for process in processes[1:]:
            output = process.stderr() + process.stdout()
            assert "ahead of this node's clock" in output and 'refused' in output, (
                process.output_tail())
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
        simulator.wait_for_output('simulation started', READY_TIMEOUT_S)
        for package, executable in FLIGHT_SOFTWARE:  # started one after the other
            extra = ['--params-file', str(VEHICLE_FILE)] if executable == 'controller' else []
            processes.append(NodeProcess(package, executable, {'use_sim_time': True},
                                         extra).start())
        flight = Flight(processes)
        flight.fly_until(0.0, 10.0)
        flight.fly_until(flight.sim_time_s() + 3.0, 30.0)  # 3 s with the flight software
        altitudes = flight.altitudes_m()
        output = simulator.stdout() + simulator.stderr()
        assert 'touchdown' not in output, simulator.output_tail()
        assert min(altitudes) > 0.9, f'fell to {min(altitudes):.2f} m'
        assert max(altitudes) < HOVER_Z_M + 0.2, f'climbed to {max(altitudes):.2f} m'
        assert abs(altitudes[-1] - HOVER_Z_M) < 0.1
        assert flight.mode_names() == {'NOMINAL'}, flight.mode_names()
        # An absurd, finite command (1e300 rad/s) is clamped to the limit, and said.
        command = flight.ros.node.create_publisher(
            Float64MultiArray, topics.ROTOR_SPEEDS_COMMAND, topics.QOS_STREAM)
        flight.ros.wait_for_subscribers(command, processes=processes)
        command.publish(Float64MultiArray(data=[1e300] * 4))
        flight.ros.wait_for(lambda: 'clamped' in simulator.stderr(), 10.0,
                            'the clamp log line', processes)
    finally:
        if flight is not None:
            flight.close()
        _stop_all(processes)


# ---- a misspelled parameter is an error naming it -------------------------------------------
def _launch(scenario: Path, bags: Path) -> subprocess.CompletedProcess:
    env = child_environment({'BIROTOR_ROOT': str(ROOT)})
    return subprocess.run(
        [sys.executable, '-m', 'birotor_tools.launcher', str(scenario), '--bags', str(bags),
         '--no-report'], env=env, capture_output=True, text=True, timeout=120.0, cwd=ROOT,
        preexec_fn=reset_signals_in_child)


def test_a_misspelled_scenario_parameter_refuses_the_run(tmp_path):
    """The launcher refuses it before it starts a node (more names: test_scenario_file_checks)."""
    text = (ROOT / 'ros_ws/scenarios/demo_inflight_failure.yaml').read_text()
    text = text.replace('duration_s: 30.0', 'duration_s: 8.0').replace(
        'controller:\n', 'controller:\n  birotor:\n    k_nonexistent: 3.0\n', 1)
    named = 'controller.birotor.k_nonexistent'
    scenario = tmp_path / 'typo.yaml'
    scenario.write_text(text)
    result = _launch(scenario, tmp_path / 'bags')
    assert result.returncode == 2, result.stdout[-2000:] + result.stderr[-2000:]
    assert named in result.stderr
    assert not (tmp_path / 'bags').exists()  # refused before any node started


_TYPOS = (  # node, its params-file section, the name it must refuse
    ('birotor_control', 'controller', 'birotor:\n      k_nonexistent: 3.0',
     'birotor.k_nonexistent'),
    ('birotor_control', 'mode_manager', 'touchdown_heigth_m: 0.1', 'touchdown_heigth_m'),
    ('birotor_planner', 'planner', 'mission:\n      dwel_s: 1.0', 'mission.dwel_s'),
    ('birotor_sim', 'simulator', 'vehicle:\n      mass_kgg: 1.0', 'vehicle.mass_kgg'),
)


def test_an_unknown_parameter_in_a_params_file_stops_the_node(tmp_path):
    """Each node, given the shared vehicle file and a params file with a typo: exit 2 and a
    line naming the parameter (rclpy alone would ignore it and fly the default)."""
    processes = []
    for package, executable, section, _named in _TYPOS:
        params = tmp_path / f'{executable}.yaml'
        params.write_text(f'{executable}:\n  ros__parameters:\n    {section}\n')
        processes.append(NodeProcess(
            package, executable, {'use_sim_time': executable != 'simulator'},
            ['--params-file', str(VEHICLE_FILE), '--params-file', str(params)]).start())
    try:
        codes = [process.wait_exit(READY_TIMEOUT_S) for process in processes]
    finally:
        for process in processes:
            process.__exit__()
    for process, code, (_package, _executable, _section, named) in zip(
            processes, codes, _TYPOS, strict=True):
        process.assert_exit(2, code)
        assert f"unknown parameter(s) for node '{process.name.split('/')[1]}': '{named}'" in (
            process.stderr()), process.output_tail()
