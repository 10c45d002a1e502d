"""The floor of the lock-step graph: its topology with no work in it. Prints numbers.

    python ros_ws/tools/bench_floor.py [--steps N] [--messages typed|raw|both]
        [--layout separate|composed|both] [--cpu-placement auto|none|both]

Why: the ceiling rclpy and Fast DDS give the lock-step graph on this machine.
This runs the graph's exact message pattern (the topics, types, QoS, readers and the
simulator -> controller -> simulator chain of one control step, docs/performance.md) between
processes that do nothing else: no physics, no control law, no trajectory, no validation. Its
real-time factor is what rclpy and Fast DDS allow this graph on this machine; the real graph
cannot be faster than its floor.

Each step the "simulator" publishes /clock, odometry, ground truth and the applied speeds,
then waits for the command of that step. The "controller" answers every odometry with a
command and a state; the "mode manager" answers it with a heartbeat; the "planner" answers
each heartbeat with a setpoint (its odometry subscription passive, as in the real planner);
the controller's setpoint and mode subscriptions are passive, as in exact sync; a "recorder"
takes every topic raw in 5 ms batches; a "launcher" holds a passive heartbeat subscription.
Every node but the simulator uses sim time (a /clock subscription of its own), as the real
nodes do. ``--messages raw`` publishes pre-serialized bytes and takes raw bytes everywhere
(what rclpy's message conversion costs); ``--layout composed`` puts controller, mode manager
and planner in one process, as ``scenario --compose`` does. ``--cpu-placement`` pins the
processes as the launcher does (birotor_tools.cpu_placement; auto pins on a 2-CPU machine).

Topics live under /bench_floor (and /clock), on the environment's ROS_DOMAIN_ID (loopback only).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

ROOT = Path(__file__).resolve().parents[2]
PREFIX = '/bench_floor/'
PERIOD_NS = 10_000_000  # the graph's control period, 10 ms
CLOCK_TICKS = os.sysconf('SC_CLK_TCK') if hasattr(os, 'sysconf') else 100
ROLES = ('controller', 'mode_manager', 'planner', 'recorder', 'launcher')


def _qos():
    from birotor_msgs_py import topics
    return topics.QOS_STREAM


def _types():
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64MultiArray

    from birotor_msgs.msg import ControllerState, FlightMode, TrajectorySetpoint
    return {'clock': Clock, 'odometry': Odometry, 'ground_truth': Odometry,
            'applied': Float64MultiArray, 'command': Float64MultiArray,
            'state': ControllerState, 'heartbeat': FlightMode, 'setpoint': TrajectorySetpoint}


class _Endpoint:
    """Publishes one topic, as a message or as pre-serialized bytes."""

    def __init__(self, node, name: str, raw: bool) -> None:
        from rclpy.serialization import serialize_message

        from birotor_msgs_py.conversions import odometry_message
        message_type = _types()[name]
        qos = _qos() if name != 'clock' else 10
        self.publisher = node.create_publisher(message_type, _topic(name), qos)
        if name in ('odometry', 'ground_truth'):
            self.message = odometry_message(0, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0),
                                            (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 7.0))
        else:
            self.message = message_type()
        if hasattr(self.message, 'data'):
            self.message.data = [0.0, 1.0, 2.0, 3.0]
        self.payload = serialize_message(self.message) if raw else self.message

    def publish(self) -> None:
        self.publisher.publish(self.payload)


def _topic(name: str) -> str:
    """/clock is the real one (the nodes' time sources read it); the rest under PREFIX."""
    return '/clock' if name == 'clock' else PREFIX + name


def _subscribe(node, name: str, callback, raw: bool, passive: bool = False):
    from birotor_node_kit.executor import set_passive
    subscription = node.create_subscription(_types()[name], _topic(name), callback,
                                            _qos(), raw=raw)
    set_passive(subscription, passive)
    return subscription


def _make_role_node(role: str, raw: bool):
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    node = Node(f'floor_{role}', parameter_overrides=[
        Parameter('use_sim_time', value=role != 'launcher')])
    if role == 'controller':
        command = _Endpoint(node, 'command', raw)
        state = _Endpoint(node, 'state', raw)

        def on_odometry(_message) -> None:
            command.publish()
            state.publish()
        _subscribe(node, 'odometry', on_odometry, raw)
        _subscribe(node, 'setpoint', lambda _m: None, raw, passive=True)
        _subscribe(node, 'heartbeat', lambda _m: None, raw, passive=True)
    elif role == 'mode_manager':
        heartbeat = _Endpoint(node, 'heartbeat', raw)
        _subscribe(node, 'odometry', lambda _m: heartbeat.publish(), raw)
    elif role == 'planner':
        setpoint = _Endpoint(node, 'setpoint', raw)
        _subscribe(node, 'heartbeat', lambda _m: setpoint.publish(), raw)
        _subscribe(node, 'odometry', lambda _m: None, raw, passive=True)
    elif role == 'recorder':
        from birotor_node_kit.executor import take_queued
        subscriptions = [_subscribe(node, name, lambda _m: None, True, passive=True)
                         for name in _types() if name != 'clock']
        subscriptions.append(node.create_subscription(
            _types()['clock'], _topic('clock'), lambda _m: None, 10, raw=True))

        def batch() -> None:
            for subscription in subscriptions:
                take_queued(subscription, limit=100)
        node.create_timer(0.005, batch, clock=_steady_clock())
    elif role == 'launcher':
        _subscribe(node, 'heartbeat', lambda _m: None, raw, passive=True)
        node.create_timer(0.1, lambda: None, clock=_steady_clock())
    else:
        raise ValueError(f'unknown role {role!r}')
    return node


def _steady_clock():
    from rclpy.clock import Clock, ClockType
    return Clock(clock_type=ClockType.STEADY_TIME)


def run_roles(roles: list[str], raw: bool) -> int:
    """A process of graph nodes: spin until SIGINT."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from birotor_node_kit.executor import StaticSingleThreadedExecutor
    rclpy.init()
    executor = StaticSingleThreadedExecutor()
    nodes = [_make_role_node(role, raw) for role in roles]
    for node in nodes:
        executor.add_node(node)
    print('ready', flush=True)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        print(f'{"+".join(roles)}: {executor.wake_count} wake-ups, {executor.callbacks_run} '
              'callbacks', file=sys.stderr, flush=True)
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def run_simulator(steps: int, raw: bool, warmup: int) -> int:
    """The lock-step loop; prints 'start' after the warm-up and 'end <wall s>' at the end."""
    import rclpy
    from rclpy.node import Node

    from birotor_node_kit.executor import StaticSingleThreadedExecutor
    from birotor_node_kit.stamps import from_nanoseconds
    rclpy.init()
    node = Node('floor_simulator')
    executor = StaticSingleThreadedExecutor()
    executor.add_node(node)
    clock, odometry, ground_truth, applied = (
        _Endpoint(node, name, raw) for name in ('clock', 'odometry', 'ground_truth', 'applied'))
    commands = [0]
    _subscribe(node, 'command', lambda _m: commands.__setitem__(0, commands[0] + 1), raw)
    readers = {odometry: 4, clock: 5, ground_truth: 1, applied: 1}
    deadline = time.monotonic() + 15.0
    while any(e.publisher.get_subscription_count() < n for e, n in readers.items()) or \
            node.count_publishers(_topic('command')) < 1:
        if time.monotonic() > deadline:
            counts = {name: e.publisher.get_subscription_count()
                      for name, e in zip(('clock', 'odometry', 'ground_truth', 'applied'),
                                         readers, strict=True)}
            print(f'error: the graph did not connect within 15 s: readers {counts}, command '
                  f"publishers {node.count_publishers(_topic('command'))}", file=sys.stderr)
            return 1
        executor.spin_once(timeout_sec=0.05)
    time.sleep(1.0)  # let the remaining matches settle (both directions)
    started = 0.0
    for step in range(steps + warmup):
        if step == warmup:
            print('start', flush=True)
            started = time.perf_counter()
        if not raw:
            stamp = from_nanoseconds(step * PERIOD_NS)
            clock.message.clock = stamp
            odometry.message.header.stamp = stamp
            ground_truth.message.header.stamp = stamp
        for endpoint in (clock, odometry, ground_truth, applied):
            endpoint.publish()
        expected = step + 1
        step_deadline = time.monotonic() + 5.0
        while commands[0] < expected:
            executor.spin_once(timeout_sec=0.1)
            if time.monotonic() > step_deadline:
                print(f'error: no command for step {step} within 5 s', file=sys.stderr)
                return 1
    print(f'end {time.perf_counter() - started:.6f}', flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def _cpu_s(pid: int) -> float:
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS


def measure(steps: int, raw: bool, composed: bool, cpu_placement: str = 'none'
            ) -> tuple[float, dict[str, float]]:
    """(real-time factor, CPU per step in us by process) of one floor run."""
    from birotor_tools.cpu_placement import affinity_preexec, plan_placement, usable_cpus
    groups = [['controller', 'mode_manager', 'planner'], ['recorder'], ['launcher']] \
        if composed else [[role] for role in ROLES]
    placement = plan_placement(cpu_placement, usable_cpus(),
                               'composed' if composed else 'separate')

    def cpus(group: list[str]):
        return placement.cpus_of('flight_software' if len(group) > 1 else group[0])
    messages = ['--raw'] if raw else []
    children = []
    try:
        for group in groups:
            children.append(subprocess.Popen(
                [sys.executable, __file__, '--role', ','.join(group)] + messages,
                stdout=subprocess.PIPE, text=True, preexec_fn=affinity_preexec(cpus(group))))
        for child in children:
            child.stdout.readline()  # 'ready'
        simulator = subprocess.Popen(
            [sys.executable, __file__, '--role', 'simulator', '--steps', str(steps)] + messages,
            stdout=subprocess.PIPE, text=True,
            preexec_fn=affinity_preexec(placement.cpus_of('simulator')))
        everyone = {'simulator': simulator} | {
            '+'.join(group): child for group, child in zip(groups, children, strict=True)}
        line = simulator.stdout.readline()
        if line.strip() != 'start':
            raise RuntimeError(f'the floor simulator failed: {line!r}')
        before = {name: _cpu_s(p.pid) for name, p in everyone.items()}
        line = simulator.stdout.readline()
        after = {name: _cpu_s(p.pid) for name, p in everyone.items()}
        if not line.startswith('end '):
            raise RuntimeError(f'the floor simulator failed: {line!r}')
        wall_s = float(line.split()[1])
        simulator.wait(timeout=30)
        return (steps * PERIOD_NS * 1e-9 / wall_s,
                {name: (after[name] - before[name]) / steps * 1e6 for name in everyone})
    finally:
        for child in children:
            child.send_signal(signal.SIGINT)
        for child in children:
            try:
                child.wait(timeout=10)
            except subprocess.TimeoutExpired:
                child.kill()


def main() -> int:
    """Print the message floor of the lock-step graph; the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--steps', type=int, default=3000, help='control steps measured')
    parser.add_argument('--messages', choices=('typed', 'raw', 'both'), default='both')
    parser.add_argument('--layout', choices=('separate', 'composed', 'both'), default='both')
    parser.add_argument('--cpu-placement', choices=('auto', 'none', 'both'), default='both',
                        help="as the launcher's --cpu-placement")
    parser.add_argument('--role', help=argparse.SUPPRESS)
    parser.add_argument('--raw', action='store_true', help=argparse.SUPPRESS)
    args = parser.parse_args()
    if os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE') != 'LOCALHOST':
        print('error: set ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (source ros_ws/env.sh)',
              file=sys.stderr)
        return 2
    if args.role == 'simulator':
        return run_simulator(args.steps, args.raw, warmup=200)
    if args.role:
        return run_roles(args.role.split(','), args.raw)
    if args.steps < 100:
        parser.error('--steps must be at least 100')
    print('| messages | layout | cpu placement | RTF | CPU per step, all processes (us) | '
          'by process (us) |')
    print('| --- | --- | --- | ---: | ---: | --- |')
    placements = ('auto', 'none') if args.cpu_placement == 'both' else (args.cpu_placement,)
    for messages in (('typed', 'raw') if args.messages == 'both' else (args.messages,)):
        for layout in (('separate', 'composed') if args.layout == 'both' else (args.layout,)):
            for placement in placements:
                rtf, cpu = measure(args.steps, messages == 'raw', layout == 'composed',
                                   placement)
                detail = ', '.join(f'{name} {us:.0f}' for name, us in cpu.items())
                print(f'| {messages} | {layout} | {placement} | {rtf:.2f} | '
                      f'{sum(cpu.values()):.0f} | {detail} |', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
