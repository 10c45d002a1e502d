"""The scenario launcher: runs the whole graph for one scenario file and judges the landing.

    ros2 run birotor_tools scenario ros_ws/scenarios/demo_inflight_failure.yaml [--real-time]
        [--bags DIR] [--no-report] [--timeout-s S] [--compose] [--cpu-placement auto|none]
        [--cpu-latency none|hold] [--foxglove [PORT]] [--real-time-factor X]

launch / launch_ros are not on PyPI, so this is the project's own small launcher (on a real
Jazzy it runs the same way). This module is its command line and the sequence of a run; the
jobs are in supervision.py (processes), start_gate.py (the domain and the release),
run_monitor.py (progress and the end) and run_summary.py (summary.json, the report). It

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
import json
import os
from pathlib import Path
import sys
import time

from birotor_msgs_py import topic_names as names
from birotor_msgs_py.topic_names import absolute
from birotor_node_kit.processes import ChildProcess
from birotor_tools.cpu_latency import DEFAULT_POLICY as DEFAULT_LATENCY_POLICY
from birotor_tools.cpu_latency import POLICIES as LATENCY_POLICIES
from birotor_tools.cpu_latency import request_cpu_latency
from birotor_tools.cpu_placement import (
    POLICIES,
    plan_placement,
    read_affinity,
    recorder_batch_period_s,
    usable_cpus,
)
from birotor_tools.run_monitor import Monitor, supervise, wall_phases
from birotor_tools.run_summary import cpu_placement_record, finish, run_dir_name
from birotor_tools.scenario import (
    NODES,
    Scenario,
    ScenarioError,
    load_scenario,
    repo_root,
    resolve_hover,
    write_params_file,
)
from birotor_tools.start_gate import check_domain_free, release_simulator, wait_for_graph
from birotor_tools.supervision import (
    INTERRUPTED,
    INTERRUPTIBLE,
    STOP_REQUESTED,
    LaunchError,
    NodeExitedError,
    install_stop_handlers,
    start_node,
    stop_processes,
    wait_for,
)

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
GRAPH_TOPICS = tuple(absolute(name) for name in (
    names.ODOMETRY, names.ODOMETRY_GROUND_TRUTH, names.ROTOR_SPEEDS_COMMAND,
    names.ROTOR_SPEEDS_APPLIED, names.FAULT_INJECTED, names.FLIGHT_MODE,
    names.TRAJECTORY_SETPOINT, names.TRAJECTORY_PATH, names.CONTROLLER_STATE, names.TOUCHDOWN,
    names.VEHICLE_TRANSFORM, names.VEHICLE_MARKERS, names.VEHICLE_TRAIL, '/rosout',
    names.FAILURE_DETECTOR_STATE, names.FAULT_TRIGGERED))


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
    run_dir = run_dir_name(bags_dir, scenario.name)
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
    processes: list[ChildProcess] = []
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
        processes.append(start_node('recorder', [
            '--ros-args', '-p', f'output:={run_dir}', '-p', f'topics:={json.dumps(topics)}',
            '-p', f'compression:={scenario.record_compression}', '-p', 'use_sim_time:=true',
            '-p', f'batch_period:={float(batch_period_s)!r}'],
            recorder_log, placement.cpus_of('recorder')))
        wait_for(lambda: run_dir.is_dir(), 30.0, 'the recorder to create the bag',
                  processes)
        (run_dir / 'logs').mkdir()
        (run_dir / 'params').mkdir()
        composed: list[str] = []  # --params-file arguments of the composed nodes
        # The simulator first (its start-up is the longest), paused: the clock starts only
        # when release_simulator sets 'paused' to false, once the recorder has subscribed to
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
            processes.append(start_node(name, arguments, run_dir / 'logs' / f'{name}.log',
                                           placement.cpus_of(name)))
        if foxglove is not None:  # off the lock-step chain's CPU: it only serves clients
            processes.append(start_node(
                'foxglove_bridge', ['--ros-args', '-p', f'port:={foxglove}'],
                run_dir / 'logs' / 'foxglove_bridge.log',
                placement.cpus_of('recorder')))
        wait_for_graph(monitor, recorder_log, topics, processes)
        release_simulator(monitor, processes)
        failure = supervise(scenario, processes, monitor, timeout_s)
    except LaunchError as error:
        failure = str(error)
        exited_early = error.name if isinstance(error, NodeExitedError) else None
    except KeyboardInterrupt:
        failure = INTERRUPTED
    finally:
        applied = {p.name: read_affinity(p.pid) for p in processes if p.running()}
        applied['launcher'] = read_affinity(os.getpid())
        stop_begin = time.monotonic()
        codes, unclean = stop_processes(processes)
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
                 if code not in (0, -2) and name not in unclean}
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
                    f'{p.name} (exit {p.returncode})' for p in processes) + where,
                    file=sys.stderr)
            return 2
        for process in processes:  # each failed node's log tail, once
            if process.name in bad_exits or process.name == exited_early or \
                    process.returncode not in (0, -2, None):
                print(f'--- {process.name} (exit {process.returncode}), last lines of '
                      f'{process.stdout_path}:\n{process.tail()}', file=sys.stderr)
        return 2
    phases = wall_phases(wall_start, monitor.first_seen if monitor else None,
                         monitor.last_seen if monitor else None, stop_begin, stopped)
    INTERRUPTIBLE.set()
    try:
        if STOP_REQUESTED.is_set():
            raise KeyboardInterrupt
        return finish(scenario, run_dir, wall_s, make_report, unclean, layout,
                      cpu_placement_record(placement, applied, batch_period_s),
                      latency.as_dict(), phases,
                      monitor.stepping_real_time_factor() if monitor else None)
    except KeyboardInterrupt:
        print(f'launcher: FAILED: {INTERRUPTED} while writing the summary and the report; the '
              f'bag is complete in {run_dir} (the report: ros2 run birotor_tools report '
              f'{run_dir})', file=sys.stderr)
        return 2
    finally:
        INTERRUPTIBLE.clear()


def main(argv: list[str] | None = None) -> int:
    """``ros2 run birotor_tools scenario``: the command line (module docstring); the exit code."""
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
    install_stop_handlers()
    return run(scenario, bags, args.timeout_s, not args.no_report, args.compose,
               args.cpu_placement, args.cpu_latency, args.foxglove)



if __name__ == '__main__':
    sys.exit(main())
