"""The scenario launcher: runs the whole graph for one scenario file and judges the landing.

    ros2 run birotor_tools scenario ros_ws/scenarios/demo_inflight_failure.yaml [--real-time]
        [--bags DIR] [--no-report] [--timeout-s S] [--compose] [--cpu-placement auto|none]
        [--cpu-latency none|hold] [--foxglove [PORT]] [--real-time-factor X]

launch / launch_ros are not on PyPI, so this is the project's own small launcher (on a real
Jazzy it runs the same way). It

1. validates the scenario (ScenarioError names a bad key), looks at the ROS domain first
   and refuses to start (exit 2, before any node) when another graph is there (a node named
   as a run's, or a publisher on one of the graph's topics: check_domain_free), and creates
   the run directory bags/<scenario>-<YYYYmmdd-HHMMSS>/ through the recorder, which writes
   the rosbag2 bag (<dir>_0.mcap + metadata.yaml) into it;
2. starts every node as its own process, the same executables `ros2 run` starts, each told
   by the kernel to end with the launcher (SIGTERM when it dies, even by SIGKILL:
   lifeline.py), with
   --params-file (the vehicle file and the node's parameters, kept in <run>/params/) and the
   logs in <run>/logs/; the simulator starts first and paused, and the launcher releases it
   (``paused`` := false) once the recorder has subscribed to every topic and every node is
   discovered, after which the simulator starts the clock once all odometry subscribers
   (controller, planner, mode manager, recorder) are matched; a graph topic with more
   publishers than the run's own (another run on the domain) fails the run; with
   ``--compose`` the three flight-software nodes share one process instead
   (``birotor_tools container``, named flight_software in the logs), which is faster
   (docs/performance.md); on a 2-CPU machine each process is pinned to the CPU that
   cpu_placement.py plans (``--cpu-placement none``: the kernel decides), recorded with what
   each process got in summary.json; the recorder's batch period goes with the placement
   (cpu_placement.recorder_batch_period_s); with ``--cpu-latency hold`` (opt-in: it changes
   a machine-wide power setting), in lock-step, where /dev/cpu_dma_latency is writable, a
   0 us CPU wake-up latency request is held while the run lasts (cpu_latency.py), recorded
   in summary.json either way;
3. watches: a node that exits ends the run at once with its exit code and the tail of its
   log; prints progress (sim time, mode, distance to the landing point) every second;
   Ctrl-C or SIGTERM at any moment stops every node and exits 2;
4. ends 1 s of sim time after DISARMED or at the scenario's duration, stops every process
   with SIGINT (SIGKILL after a grace period, reported), leaving none behind;
5. writes <run>/summary.json (landed, landing error, touchdown speed, tilt, tracking errors,
   saturation, sim and wall time, real-time factor, messages recorded and dropped) and the
   report figures in <run>/report/; exit code 0 only when the vehicle landed within the
   scenario's tolerance, 1 when it did not, 2 when the run could not be carried out.
"""

from __future__ import annotations

import argparse
import dataclasses
from dataclasses import dataclass
import datetime as dt
import json
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time

from birotor_tools.cpu_latency import DEFAULT_POLICY as DEFAULT_LATENCY_POLICY
from birotor_tools.cpu_latency import POLICIES as LATENCY_POLICIES
from birotor_tools.cpu_latency import request_cpu_latency
from birotor_tools.cpu_placement import (
    POLICIES,
    Placement,
    affinity_preexec,
    plan_placement,
    read_affinity,
    recorder_batch_period_s,
    usable_cpus,
)
from birotor_tools.lifeline import die_with_parent
from birotor_tools.scenario import (
    NODES,
    Scenario,
    ScenarioError,
    load_scenario,
    resolve_hover,
    write_params_file,
)

MODE_NAMES = {0: 'NOMINAL', 1: 'FAILURE_DETECTED', 2: 'EMERGENCY_LANDING', 3: 'LANDED',
              4: 'DISARMED', 5: 'RECOVERY'}
_EXECUTABLES = {
    'simulator': ('birotor_sim', 'simulator'),
    'mode_manager': ('birotor_control', 'mode_manager'),
    'planner': ('birotor_planner', 'planner'),
    'controller': ('birotor_control', 'controller'),
    'recorder': ('birotor_tools', 'record'),
    'flight_software': ('birotor_tools', 'container'),
    'foxglove_bridge': ('birotor_tools', 'foxglove_bridge'),
}
# The nodes --compose puts in one container process. They start in NODES order, but the
# container gets the controller first: its executor then runs the controller's callbacks
# before the others' when the odometry wakes them all (the controller is on the simulator's
# critical path; the heartbeat and the setpoint are needed two periods later).
FLIGHT_SOFTWARE = ('mode_manager', 'planner', 'controller')
CONTAINER_ORDER = ('controller', 'mode_manager', 'planner')
# Nodes that subscribe to odometry, plus the recorder: the simulator waits for all of them.
_ODOMETRY_SUBSCRIBERS = 4
# Every topic the graph publishes that a bag needs. /clock is left out: the player publishes
# /clock from the log times (as rosbag2's --clock), and a 100 Hz /clock costs the recorder a
# callback per step.
GRAPH_TOPICS = (
    '/odometry', '/odometry/ground_truth', '/rotor_speeds/command',
    '/rotor_speeds/applied', '/fault/injected', '/flight_mode', '/trajectory/setpoint',
    '/trajectory/path', '/controller/state', '/touchdown', '/vehicle/transform',
    '/vehicle/markers', '/vehicle/trail', '/rosout', '/failure_detector/state',
    '/fault/triggered',
)


#: The failure of a run stopped by Ctrl-C (SIGINT) or SIGTERM.
INTERRUPTED = 'interrupted (Ctrl-C)'


#: Set by the SIGINT / SIGTERM handler. While the graph runs, the handler only sets it, and
#: every wait of the run checks it (_check_alive: a stop follows within one 50 ms poll). A
#: KeyboardInterrupt raised by the handler could land anywhere, and did: inside rclpy's C++
#: (a take then fails with "Unable to convert call argument"), inside Python's at-fork
#: callbacks (printed as "Exception ignored in _releaseLock" and dropped), inside Popen after
#: the fork (the Popen object, and with it the node, lost), or in the middle of stopping the
#: nodes. Only while the summary and report are written (INTERRUPTIBLE: plain Python, no
#: rclpy) does the handler raise KeyboardInterrupt at once.
STOP_REQUESTED = threading.Event()
INTERRUPTIBLE = threading.Event()


def _on_stop_signal(_signal_number, _frame) -> None:
    STOP_REQUESTED.set()
    if INTERRUPTIBLE.is_set():
        raise KeyboardInterrupt


class LaunchError(RuntimeError):
    """The run could not be carried out (a node died, a timeout); the message says why."""


class NodeExitedError(LaunchError):
    """A node ended before the run did (its log's tail is printed once, with the others')."""

    def __init__(self, name: str, code: int) -> None:
        super().__init__(f'{name} exited early with code {code}')
        self.name = name


def repo_root() -> Path:
    """The repository root: $BIROTOR_ROOT (set by ros_ws/env.sh) or the working directory."""
    return Path(os.environ.get('BIROTOR_ROOT', os.getcwd())).resolve()


def executable(package: str, name: str) -> str:
    """<prefix>/lib/<package>/<name>, as `ros2 run` finds it."""
    from ament_index_python.packages import get_package_prefix
    path = Path(get_package_prefix(package)) / 'lib' / package / name
    if not os.access(path, os.X_OK):
        raise LaunchError(f'executable {path} not found (run make setup)')
    return str(path)


@dataclass
class Process:
    """A child process of the run with its log file."""

    name: str
    popen: subprocess.Popen
    log_path: Path

    def tail(self, lines: int = 15) -> str:
        try:
            text = self.log_path.read_text(errors='replace').splitlines()
        except OSError:
            return '(no log)'
        return '\n'.join('    ' + line for line in text[-lines:])


def child_environment() -> dict[str, str]:
    """The children's environment: loopback-only discovery, the run's domain."""
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = env.get('ROS_AUTOMATIC_DISCOVERY_RANGE',
                                                   'LOCALHOST') or 'LOCALHOST'
    env.setdefault('PYTHONUNBUFFERED', '1')
    return env


def start_process(name: str, arguments: list[str], log_path: Path,
                  cpus: frozenset[int] | None = None) -> Process:
    """Start a node's executable, pinned to ``cpus`` (None: the launcher's CPUs)."""
    package, exe = _EXECUTABLES[name]
    log = open(log_path, 'w')  # noqa: SIM115 - closed when the process ends
    from birotor_msgs_py.node_support import reset_signals_in_child
    # SIGTERM when the launcher dies, even by SIGKILL (lifeline.py): no node outlives its run.
    popen = subprocess.Popen([executable(package, exe), *arguments], stdout=log,
                             stderr=subprocess.STDOUT, env=child_environment(),
                             start_new_session=True,
                             preexec_fn=affinity_preexec(cpus, die_with_parent(
                                 then=reset_signals_in_child)))
    return Process(name, popen, log_path)


def cpu_seconds(pid: int) -> float | None:
    """User + system CPU time of a running process (Linux /proc), None elsewhere."""
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')
    except (OSError, ValueError, IndexError):
        return None


def stop_processes(processes: list[Process], grace_s: float = 20.0) -> dict[str, int]:
    """SIGINT every process (reverse start order), SIGKILL after grace_s; exit codes."""
    usage = {p.name: cpu_seconds(p.popen.pid) for p in processes if p.popen.poll() is None}
    if usage:
        print('launcher: CPU time per process: ' + ', '.join(
            f'{name} {seconds:.1f} s' for name, seconds in usage.items() if seconds is not None),
            flush=True)
    for process in reversed(processes):
        if process.popen.poll() is None:
            process.popen.send_signal(signal.SIGINT)
    codes: dict[str, int] = {}
    # SIGINT, then SIGTERM after half the grace period, then SIGKILL (reported).
    for signal_number, wait_s in ((signal.SIGTERM, grace_s / 2), (signal.SIGKILL, grace_s / 2)):
        deadline = time.monotonic() + wait_s
        for process in reversed(processes):
            if process.name in codes:
                continue
            try:
                codes[process.name] = process.popen.wait(
                    timeout=max(0.05, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                continue
        for process in processes:
            if process.name not in codes and process.popen.poll() is None:
                UNCLEAN_SHUTDOWN.append(process.name)
                print(f'launcher: {process.name} still running after SIGINT: sending '
                      f'{signal.Signals(signal_number).name}', file=sys.stderr)
                process.popen.send_signal(signal_number)
    for process in processes:
        if process.name not in codes:
            codes[process.name] = process.popen.wait()
    return codes


# Real-time factor of the stepping alone (sim seconds per wall second once the clock runs).
STEPPING_RTF: list[float] = []

# Names of processes that needed more than SIGINT to stop in this run (reported in the
# summary: a node must end on Ctrl-C).
UNCLEAN_SHUTDOWN: list[str] = []


class Monitor:
    """The launcher's own node: flight mode, vehicle transform and touchdown, for progress."""

    def __init__(self) -> None:
        from geometry_msgs.msg import TransformStamped
        import rclpy

        from birotor_msgs.msg import FlightMode, Touchdown
        from birotor_msgs_py import topics
        from birotor_msgs_py.executor import make_executor, set_passive
        self._rclpy = rclpy
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('scenario_launcher', context=self.context)
        self.executor = make_executor(context=self.context)
        self.executor.add_node(self.node)
        self.mode = None
        self.mode_stamp_s = 0.0
        self.disarmed_at_s: float | None = None
        self.time_s = 0.0
        self.position = None
        self.touchdown = None
        self.first_seen: tuple[float, float] | None = None  # (wall, sim) of the first step
        self.last_seen: tuple[float, float] | None = None
        # The mode heartbeat comes every control period: it is taken when the monitor wakes
        # (every spin timeout, or for the transform) instead of waking it (set_passive).
        set_passive(self.node.create_subscription(FlightMode, topics.FLIGHT_MODE,
                                                  self._on_mode, topics.QOS_LATCHED_STREAM,
                                                  raw=True))
        # The 10 Hz transform is enough for progress and costs far less than odometry.
        self.node.create_subscription(TransformStamped, topics.VEHICLE_TRANSFORM,
                                      self._on_transform, topics.QOS_STREAM)
        self.node.create_subscription(Touchdown, topics.TOUCHDOWN, self._on_touchdown,
                                      topics.QOS_LATCHED)

    def _on_mode(self, message: bytes) -> None:
        from birotor_msgs_py.conversions import InvalidMessageError, flight_mode_sample
        try:
            heartbeat = flight_mode_sample(message)
        except InvalidMessageError:
            return  # the nodes themselves log what they reject; progress goes on without it
        stamp = heartbeat.stamp_ns * 1e-9
        if stamp >= self.mode_stamp_s:
            self.mode, self.mode_stamp_s = heartbeat.mode, stamp
            if heartbeat.mode == 4 and self.disarmed_at_s is None:
                self.disarmed_at_s = stamp

    def _on_transform(self, message) -> None:
        self.time_s = message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
        now = time.monotonic()
        if self.first_seen is None:
            self.first_seen = (now, self.time_s)
        self.last_seen = (now, self.time_s)
        p = message.transform.translation
        self.position = (p.x, p.y, p.z)

    def _on_touchdown(self, message) -> None:
        self.touchdown = message

    def spin(self, seconds: float) -> None:
        self.executor.spin_once(timeout_sec=seconds)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)


def run(scenario: Scenario, bags_dir: Path, timeout_s: float, make_report: bool,
        compose: bool = False, cpu_placement: str = 'auto',
        cpu_latency: str = DEFAULT_LATENCY_POLICY, foxglove: int | None = None) -> int:
    """Run one scenario; returns the exit code (0 = landed within tolerance).

    compose: the flight-software nodes in one container process instead of three.
    cpu_placement: a cpu_placement.POLICIES entry ('auto': pinned on a 2-CPU machine).
    cpu_latency: a cpu_latency.POLICIES entry ('hold': a 0 us wake-up latency request in
    lock-step where the device is writable; 'none', the default: not asked).
    foxglove: also run the Foxglove bridge on ws://127.0.0.1:<this port> (0: any free port,
    in its log), on the recorder's CPUs.
    """
    layout = 'composed' if compose else 'separate'
    placement = plan_placement(cpu_placement, usable_cpus(), layout)
    batch_period_s = recorder_batch_period_s(placement, layout)
    resolve_hover(scenario)
    stamp = dt.datetime.now().strftime('%Y%m%d-%H%M%S')
    run_dir = bags_dir / f'{scenario.name}-{stamp}'
    suffix = 1
    while run_dir.exists():
        run_dir = bags_dir / f'{scenario.name}-{stamp}-{suffix}'
        suffix += 1
    bags_dir.mkdir(parents=True, exist_ok=True)
    recorder_log = bags_dir / f'.{run_dir.name}.recorder.log'
    print(f"launcher: scenario '{scenario.name}' ({scenario.path}), "
          f"{'lock-step' if scenario.lockstep else 'real time'}, ROS_DOMAIN_ID="
          f"{os.environ.get('ROS_DOMAIN_ID', '0')}, run directory {run_dir}", flush=True)
    print(f'launcher: CPU placement {placement.policy}: {placement.reason}', flush=True)
    latency = request_cpu_latency(cpu_latency, scenario.lockstep)
    print(f'launcher: CPU latency {latency.policy}: {latency.reason}', flush=True)
    own_cpus = placement.cpus_of('launcher')
    launcher_cpus = usable_cpus() if own_cpus else None
    if own_cpus:
        # this thread's affinity, inherited by the threads of the launcher's own node
        os.sched_setaffinity(0, own_cpus)
    applied: dict[str, list[int] | None] = {}
    processes: list[Process] = []
    monitor = None
    wall_start = time.monotonic()
    codes: dict[str, int] = {}
    failure: str | None = None
    exited_early: str | None = None  # the node whose exit ended the run
    try:
        # The launcher's own node first, to look at the domain before any node of this run
        # starts: another run there would take this run's commands and parameters, and its
        # own flight would be mixed with this one's.
        monitor = Monitor()
        check_domain_free(monitor)
        topics = list(scenario.record_topics) or list(GRAPH_TOPICS)
        processes.append(start_process('recorder', [
            '--ros-args', '-p', f'output:={run_dir}', '-p', f'topics:={json.dumps(topics)}',
            '-p', f'compression:={scenario.record_compression}', '-p', 'use_sim_time:=true',
            '-p', f'batch_period:={float(batch_period_s)!r}'],
            recorder_log, placement.cpus_of('recorder')))
        _wait_for(lambda: run_dir.is_dir(), 30.0, 'the recorder to create the bag',
                  processes)
        (run_dir / 'logs').mkdir()
        (run_dir / 'params').mkdir()
        composed: list[str] = []  # --params-file arguments of the composed nodes
        # The simulator first (its start-up is the longest), paused: the clock starts only
        # when _release_simulator sets 'paused' to false, once the recorder has subscribed to
        # every topic and the nodes have discovered each other. Starting every node at once
        # and gating the first step saves 0.6-0.9 s of a 3 s start-up (docs/performance.md).
        for name in ('simulator', *(n for n in NODES if n != 'simulator')):
            parameters = dict(scenario.node_parameters[name])
            parameters['use_sim_time'] = name != 'simulator'
            if name == 'simulator':
                parameters['wait_for_subscribers'] = _ODOMETRY_SUBSCRIBERS
                parameters['paused'] = True
            params_file = run_dir / 'params' / f'{name}.yaml'
            write_params_file(params_file, name, parameters)
            arguments = ['--ros-args', '--params-file', str(params_file)]
            if name in ('simulator', 'controller', 'mode_manager'):
                arguments[1:1] = ['--params-file', str(scenario.vehicle_file)]
            if compose and name in FLIGHT_SOFTWARE:
                composed += arguments[1:]
                if name != FLIGHT_SOFTWARE[-1]:
                    continue
                name, arguments = 'flight_software', [*CONTAINER_ORDER, '--ros-args', *composed]
            processes.append(start_process(name, arguments, run_dir / 'logs' / f'{name}.log',
                                           placement.cpus_of(name)))
        if foxglove is not None:  # off the lock-step chain's CPU: it only serves clients
            processes.append(start_process(
                'foxglove_bridge', ['--ros-args', '-p', f'port:={foxglove}'],
                run_dir / 'logs' / 'foxglove_bridge.log',
                placement.cpus_of('recorder')))
        _wait_for_graph(monitor, recorder_log, topics, processes)
        _release_simulator(monitor, processes)
        failure = _supervise(scenario, processes, monitor, timeout_s)
        if monitor.first_seen and monitor.last_seen and \
                monitor.last_seen[0] > monitor.first_seen[0]:
            STEPPING_RTF.append((monitor.last_seen[1] - monitor.first_seen[1])
                                / (monitor.last_seen[0] - monitor.first_seen[0]))
    except LaunchError as error:
        failure = str(error)
        exited_early = error.name if isinstance(error, NodeExitedError) else None
    except KeyboardInterrupt:
        failure = INTERRUPTED
    finally:
        applied = {p.name: read_affinity(p.popen.pid) for p in processes
                   if p.popen.poll() is None}
        applied['launcher'] = read_affinity(os.getpid())
        stop_begin = time.monotonic()
        codes = stop_processes(processes)
        stopped = time.monotonic()
        latency.release()
        if monitor is not None:
            monitor.close()
        if launcher_cpus:
            os.sched_setaffinity(0, launcher_cpus)
        if recorder_log.exists():
            if (run_dir / 'logs').is_dir():
                recorder_log.replace(run_dir / 'logs' / 'recorder.log')
    if STOP_REQUESTED.is_set() and failure is None:
        failure = INTERRUPTED  # Ctrl-C while the nodes were being stopped at the end
    wall_s = time.monotonic() - wall_start
    bad_exits = {name: code for name, code in codes.items()
                 if code not in (0, -2) and name not in UNCLEAN_SHUTDOWN}
    if failure is None and bad_exits:
        failure = 'a node exited with an error at shutdown: ' + ', '.join(
            f'{n} ({c})' for n, c in bad_exits.items())
    if failure is not None:
        print(f'launcher: FAILED: {failure}', file=sys.stderr)
        if failure == INTERRUPTED:
            # Stopped on purpose: a node stopped while it was still starting may end with an
            # error (a Ctrl-C inside rclpy's import surfaces as an ImportError, exit 1), which
            # says nothing about the node. The codes are listed; the logs stay in the run.
            logs = run_dir / 'logs'
            where = (f'; their logs are in {logs}' if logs.is_dir() else
                     f'; the recorder log is {recorder_log}' if recorder_log.exists() else '')
            if processes:  # none when stopped while the domain was still being looked at
                print('launcher: stopped ' + ', '.join(
                    f'{p.name} (exit {p.popen.returncode})' for p in processes) + where,
                    file=sys.stderr)
            return 2
        for process in processes:  # each failed node's log tail, once
            if process.name in bad_exits or process.name == exited_early or \
                    process.popen.returncode not in (0, -2, None):
                print(f'--- {process.name} (exit {process.popen.returncode}), last lines of '
                      f'{process.log_path}:\n{process.tail()}', file=sys.stderr)
        return 2
    phases = wall_phases(wall_start, monitor.first_seen if monitor else None,
                         monitor.last_seen if monitor else None, stop_begin, stopped)
    INTERRUPTIBLE.set()
    try:
        if STOP_REQUESTED.is_set():
            raise KeyboardInterrupt
        return _finish(scenario, run_dir, wall_s, make_report, sorted(set(UNCLEAN_SHUTDOWN)),
                       layout, cpu_placement_record(placement, applied, batch_period_s),
                       latency.as_dict(), phases)
    except KeyboardInterrupt:
        print(f'launcher: FAILED: {INTERRUPTED} while writing the summary and the report; the '
              f'bag is complete in {run_dir} (the report: ros2 run birotor_tools report '
              f'{run_dir})', file=sys.stderr)
        return 2
    finally:
        INTERRUPTIBLE.clear()


def wall_phases(start: float, first_seen: tuple[float, float] | None,
                last_seen: tuple[float, float] | None, stop_begin: float,
                stopped: float) -> dict[str, float | None]:
    """Wall seconds of a run's start-up (until the first simulated step seen), stepping and
    shutdown (stopping the processes): where a slow run spent its time."""
    return {
        'startup': round(first_seen[0] - start, 3) if first_seen else None,
        'stepping': (round(last_seen[0] - first_seen[0], 3) if first_seen and last_seen
                     else None),
        'shutdown': round(stopped - stop_begin, 3),
    }


def _wait_for(condition, timeout_s: float, what: str, processes: list[Process]) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        _check_alive(processes)
        if time.monotonic() > deadline:
            raise LaunchError(f'timed out after {timeout_s:g} s waiting for {what}')
        time.sleep(0.05)


# Topics of the graph (publisher count, subscribers expected besides the recorder and this
# launcher): the launcher waits for all of them before it releases the simulator.
_GRAPH_TOPICS = {
    '/odometry': (1, 3),               # controller, mode manager, planner
    '/odometry/ground_truth': (1, 0),
    '/rotor_speeds/applied': (1, 0),
    '/rotor_speeds/command': (1, 1),   # simulator
    '/flight_mode': (1, 2),            # controller, planner
    '/trajectory/setpoint': (1, 1),    # controller
    '/trajectory/path': (1, 0),
    '/controller/state': (1, 1),       # mode manager (the failure detector)
    '/failure_detector/state': (1, 0),
    '/fault/injected': (1, 1),         # simulator
    '/fault/triggered': (1, 0),
    '/touchdown': (1, 1),              # mode manager
    '/vehicle/transform': (1, 0),
    '/vehicle/markers': (1, 0),
    '/vehicle/trail': (1, 0),
}
# This launcher's own subscriptions (Monitor)
_LAUNCHER_SUBSCRIPTIONS = {'/flight_mode': 1, '/vehicle/transform': 1, '/touchdown': 1}


#: Node names of a run (the launcher's own node included; the composed flight software keeps
#: the names of its nodes).
RUN_NODES = ('scenario_launcher', 'simulator', 'controller', 'mode_manager', 'planner',
             'recorder')
#: Wall seconds the launcher watches the domain before its first node starts. A running
#: graph was seen by the time the launcher's node existed, or 0.05 s later (five tries on the
#: project's 2-CPU machine, shared: Fast DDS on loopback answers a new participant's first
#: announcement at once); a domain still seen empty after this is taken as free.
DOMAIN_SETTLE_S = 0.5


def domain_occupants(node) -> list[str]:
    """What of another run (or a player, or nodes started by hand) ``node`` sees on its
    domain: nodes named as a run's, and publishers on the graph's topics. Subscribers alone
    (an echo, Foxglove) are harmless and not listed."""
    names = [name for name, _namespace in node.get_node_names_and_namespaces()]
    found = []
    for name in RUN_NODES:
        count = names.count(name) - (name == node.get_name())
        if count > 0:
            found.append(f'node /{name}' + (f' (x{count})' if count > 1 else ''))
    found += [f'{count} publisher{"s" if count > 1 else ""} on {topic}'
              for topic in _GRAPH_TOPICS if (count := node.count_publishers(topic))]
    return found


def check_domain_free(monitor: Monitor, settle_s: float = DOMAIN_SETTLE_S) -> None:
    """LaunchError, before this run starts any node, if another graph is on the domain.

    Two launchers on one ROS_DOMAIN_ID break each other: the second one's commands reach the
    first one's simulator (two publishers on /rotor_speeds/command) and its ``paused := false``
    releases the wrong simulator. Discovery needs time, so the domain is watched for
    ``settle_s`` (it ends as soon as something is seen). Two launchers started within that
    time of each other can both find the domain free; the publisher check while the run
    starts and flies (_check_no_foreign_publishers) then fails them.
    """
    deadline = time.monotonic() + settle_s
    while True:
        if STOP_REQUESTED.is_set():
            raise KeyboardInterrupt
        found = domain_occupants(monitor.node)
        if found:
            raise LaunchError(
                f"ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '0')} is in use by another "
                f"graph ({', '.join(found)}); no node of this run was started: stop the "
                'other one or choose another ROS_DOMAIN_ID')
        if time.monotonic() >= deadline:
            return
        monitor.spin(0.05)


def _check_no_foreign_publishers(node) -> None:
    """LaunchError if a graph topic has more publishers than this run's own.

    Nodes of another run (or a player) on the same ROS_DOMAIN_ID would mix their odometry and
    commands with this run's: a leftover controller once flew a later run off course. Extra
    subscribers (an echo, Foxglove) are harmless and allowed.
    """
    for topic, (publishers, _subscribers) in _GRAPH_TOPICS.items():
        count = node.count_publishers(topic)
        if count > publishers:
            raise LaunchError(
                f'{topic} has {count} publishers where this run has {publishers}: another '
                f"graph or a player runs on ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '0')}"
                " and its messages would mix with this run's; stop it or choose another "
                'ROS_DOMAIN_ID')


def _wait_for_graph(monitor: Monitor, recorder_log: Path, recorded: list[str],
                    processes: list[Process], timeout_s: float = 30.0) -> None:
    """Wait until the recorder has subscribed to, and this launcher sees, every publisher
    and subscriber of the graph's recorded topics (DDS discovery can take a few seconds;
    a message sent before it completes would be missing from the bag)."""
    node = monitor.node
    wanted = {t: c for t, c in _GRAPH_TOPICS.items() if t in recorded}

    def ready() -> bool:
        monitor.spin(0.02)
        _check_no_foreign_publishers(node)
        log = recorder_log.read_text(errors='replace') if recorder_log.exists() else ''
        for topic, (publishers, subscribers) in wanted.items():
            if f'subscribed to {topic} ' not in log:
                return False
            if node.count_publishers(topic) < publishers:
                return False
            if node.count_subscribers(topic) < \
                    subscribers + 1 + _LAUNCHER_SUBSCRIPTIONS.get(topic, 0):
                return False
        return True
    _wait_for(ready, timeout_s, 'the nodes and the recorder to discover each other',
              processes)


def _release_simulator(monitor: Monitor, processes: list[Process],
                       timeout_s: float = 30.0) -> None:
    """Set the simulator's 'paused' to false (it was started paused): the clock starts.

    The simulator still waits for its odometry subscribers and its settle time itself.
    """
    from rcl_interfaces.srv import SetParameters

    from birotor_msgs_py.node_support import (
        call_service,
        set_parameters_refusal,
        set_parameters_request,
    )
    client = monitor.node.create_client(SetParameters, '/simulator/set_parameters')
    try:
        response = call_service(client, set_parameters_request({'paused': False}),
                                lambda: monitor.spin(0.02), timeout_s,
                                check=lambda: _check_alive(processes))
    except TimeoutError as error:
        raise LaunchError(f'{error} (the simulator, to set paused := false)') from None
    finally:
        monitor.node.destroy_client(client)
    refusal = set_parameters_refusal(response)
    if refusal is not None:
        raise LaunchError(f'the simulator refused to start: {refusal}')


def _check_alive(processes: list[Process]) -> None:
    """Raise KeyboardInterrupt if a stop was asked, LaunchError if a node has ended."""
    if STOP_REQUESTED.is_set():
        raise KeyboardInterrupt
    for process in processes:
        code = process.popen.poll()
        if code is not None:
            raise NodeExitedError(process.name, code)


def _supervise(scenario: Scenario, processes: list[Process], monitor: Monitor,
               timeout_s: float) -> str | None:
    """Spin until the run ends; None when it ended normally, else why it failed."""
    last_print = 0.0
    last_progress = (time.monotonic(), -1.0)
    landing = scenario.landing_point_m
    while True:
        monitor.spin(0.05)
        _check_alive(processes)
        now = time.monotonic()
        if monitor.time_s != last_progress[1]:
            last_progress = (now, monitor.time_s)
        elif now - last_progress[0] > timeout_s:
            raise LaunchError(f'no progress of sim time for {timeout_s:g} s of wall time '
                              f'(stuck at t = {monitor.time_s:.2f} s)')
        if now - last_print >= 1.0:
            last_print = now
            _check_no_foreign_publishers(monitor.node)
            print(progress_line(monitor.time_s, monitor.mode, monitor.position, landing),
                  flush=True)
        if monitor.time_s >= scenario.duration_s - 1e-9:
            return None
        if monitor.disarmed_at_s is not None and monitor.time_s >= monitor.disarmed_at_s + 1.0:
            return None


def progress_line(time_s: float, mode: int | None,
                  position: tuple[float, float, float] | None,
                  landing: tuple[float, float, float]) -> str:
    """One progress line; '-' for what has not been received yet (the first second)."""
    distance = f'{math.dist(position, landing):6.3f} m' if position is not None else '     - m'
    return (f'  t = {time_s:7.2f} s  mode {MODE_NAMES.get(mode, "-"):18}'
            f'  distance to landing point {distance}')


def count_log_warnings(logs_dir: Path) -> dict[str, int]:
    """Per log file (node), the number of [WARN], [ERROR] and [FATAL] lines; only nonzero."""
    counts = {}
    for log in sorted(logs_dir.glob('*.log')):
        text = log.read_text(errors='replace')
        count = sum(text.count(f'[{level}]') for level in ('WARN', 'ERROR', 'FATAL'))
        if count:
            counts[log.stem] = count
    return counts


def cpu_placement_record(placement: Placement, applied: dict[str, list[int] | None],
                         recorder_batch_period: float) -> dict:
    """summary.json's cpu_placement: the plan, what each process's threads got, the
    recorder's batch period that goes with the plan, and a warning line for each process
    whose CPUs differ from the plan."""
    record = placement.as_dict()
    record['applied'] = dict(sorted(applied.items()))
    record['recorder_batch_period_s'] = recorder_batch_period
    for name, cpus in record['planned'].items():
        if name in applied and applied[name] is not None and applied[name] != cpus:
            print(f'launcher: warning: {name} ran on CPUs {applied[name]}, planned {cpus}',
                  file=sys.stderr)
    return record


def _finish(scenario: Scenario, run_dir: Path, wall_s: float, make_report: bool,
            unclean: list[str], process_layout: str, cpu_placement: dict,
            cpu_latency: dict, phases: dict[str, float | None]) -> int:
    from birotor_tools import metrics
    run_data = metrics.load_run(str(run_dir))
    summary = metrics.compute_summary(run_data)
    stats_path = run_dir / 'recording_stats.json'
    recorded = dropped = None
    if stats_path.exists():
        stats = json.loads(stats_path.read_text())
        recorded = stats.get('message_count')
        # Lost on the way: publisher sequence gaps on the graph's topics (not /rosout, whose
        # first lines are logged before the recorder subscribes) plus messages received but
        # not written.
        dropped = sum(topic.get('sequence_gaps', 0) + topic['received'] - topic['written']
                      for name, topic in stats.get('topics', {}).items() if name != '/rosout')
    sim_time = summary.get('sim_time_s') or 0.0
    summary.update({
        'scenario': scenario.name,
        'wall_time_s': round(wall_s, 3),
        'wall_phases_s': phases,
        'real_time_factor': round(sim_time / wall_s, 3) if wall_s > 0 else None,
        'stepping_real_time_factor': round(STEPPING_RTF[-1], 3) if STEPPING_RTF else None,
        'messages_recorded': recorded,
        'messages_dropped': dropped,
        'landing_tolerance_m': scenario.landing_tolerance_m,
        'unclean_shutdown': unclean,
        'process_layout': process_layout,
        'cpu_placement': cpu_placement,
        'cpu_latency': cpu_latency,
        'log_warnings': count_log_warnings(run_dir / 'logs'),
    })
    landed = metrics.landed_within_tolerance(summary, scenario.landing_tolerance_m,
                                             scenario.max_touchdown_speed_mps)
    summary['landed_within_tolerance'] = landed
    (run_dir / 'summary.json').write_text(json.dumps(summary, indent=2, sort_keys=True) + '\n')
    if make_report:
        from birotor_tools import report
        report.main([str(run_dir), '--out', str(run_dir / 'report')])
    print(f'launcher: bag     {run_dir}')
    if make_report:
        print(f'launcher: report  {run_dir / "report"}')
    print(f'launcher: summary {run_dir / "summary.json"}')
    for key in ('landed', 'landing_error_m', 'touchdown_speed_mps', 'max_tilt_deg',
                'rms_tracking_error_m', 'max_tracking_error_m', 'saturation_fraction',
                'sim_time_s', 'wall_time_s', 'wall_phases_s', 'real_time_factor',
                'stepping_real_time_factor',
                'messages_recorded',
                'messages_dropped'):
        print(f'  {key:22} {summary.get(key)}')
    if summary['log_warnings']:
        print('launcher: warnings and errors in the logs: ' + ', '.join(
            f'{name} {count}' for name, count in summary['log_warnings'].items())
            + f' (see {run_dir / "logs"})')
    verdict = 'LANDED within tolerance' if landed else 'NOT landed within tolerance'
    print(f'launcher: {verdict} ({scenario.landing_tolerance_m:g} m)')
    return 0 if landed else 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='scenario', description=__doc__.split('\n\n')[0])
    parser.add_argument('scenario', help='scenario YAML file, or the name of a shipped one '
                        '(demo_inflight_failure)')
    parser.add_argument('--real-time', action='store_true', help='run in real time')
    parser.add_argument('--bags', default=None, help='where run directories go (bags/)')
    parser.add_argument('--no-report', action='store_true', help='skip the figures')
    parser.add_argument('--timeout-s', type=float, default=30.0,
                        help='wall time without sim progress before failing')
    parser.add_argument('--compose', action='store_true',
                        help='mode manager, planner and controller in one process')
    parser.add_argument('--cpu-placement', choices=POLICIES, default='auto',
                        help='auto: on a 2-CPU machine, pin the lock-step chain and the other '
                             'processes to one CPU each (docs/performance.md); none: the kernel '
                             'places them')
    parser.add_argument('--cpu-latency', choices=LATENCY_POLICIES,
                        default=DEFAULT_LATENCY_POLICY,
                        help="none (the default): leave the CPUs' wake-up latency alone; hold: "
                             'in lock-step, hold a 0 us CPU wake-up latency request '
                             '(/dev/cpu_dma_latency, needs root, a machine-wide power setting) '
                             'while the run lasts, so that idle CPUs poll instead of halting '
                             '(docs/performance.md)')
    parser.add_argument('--foxglove', nargs='?', type=int, const=8765, default=None,
                        metavar='PORT',
                        help='also run the Foxglove bridge: watch and steer the run live on '
                             'ws://127.0.0.1:PORT (default 8765)')
    parser.add_argument('--real-time-factor', type=float, default=None, metavar='X',
                        help='at most X times real time (with --real-time: exactly; in '
                             'lock-step: the same numbers, paced to watch them)')
    parser.add_argument('--in-process', action='store_true',
                        help="fly the flight software's cores in this process, without DDS "
                             '(birotor_tools.engine): summary.json (and the report), no bag')
    args = parser.parse_args(argv)
    if args.real_time_factor is not None and not 0.01 <= args.real_time_factor <= 100.0:
        parser.error(f'--real-time-factor {args.real_time_factor:g}: valid: in [0.01, 100]')
    if args.in_process and args.foxglove is not None:
        parser.error('--foxglove serves the graph over DDS: not with --in-process')
    root = repo_root()
    try:
        scenario = load_scenario(args.scenario, root)
    except ScenarioError as error:
        print(f'launcher: invalid scenario: {error}', file=sys.stderr)
        return 2
    if args.real_time:
        scenario = dataclasses.replace(scenario, lockstep=False)  # also what the log says
        scenario.node_parameters['simulator']['lockstep'] = False
        scenario.node_parameters['controller']['input_sync'] = 'latest'
    if args.real_time_factor is not None:
        scenario.node_parameters['simulator'][
            'lockstep_real_time_factor' if scenario.lockstep else 'real_time_factor'] = \
            args.real_time_factor
    bags = Path(args.bags) if args.bags else root / 'bags'
    if args.in_process:
        from birotor_tools.engine import run_and_write
        return run_and_write(scenario, bags, not args.no_report)
    STOP_REQUESTED.clear()
    for signal_number in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signal_number, _on_stop_signal)
    return run(scenario, bags, args.timeout_s, not args.no_report, args.compose,
               args.cpu_placement, args.cpu_latency, args.foxglove)


if __name__ == '__main__':
    sys.exit(main())
