"""Helpers for the node tests over real DDS (pytest), shared by every birotor package.

* `NodeProcess`: a node executable (`<prefix>/lib/<package>/<executable>`, what `ros2 run`
  starts) as a subprocess with `--ros-args`, its stdout and stderr in files that can be read
  while it runs, stopped with SIGINT (or SIGTERM) and checked: exit code, no Traceback.
* `RecorderProcess`: the recorder (``python -m birotor_tools.record_node``) the same way,
  its result (exit code, recording_stats.json, output) returned by `stop`.
* `RosTestNode`: the test's own rclpy Context, node and executor (as rclpy's and
  rosbag2_py's own tests do), torn down in reverse order; `wait_for` spins the executor
  until a condition holds or a timeout expires (never a guessed sleep); `observe` spins for
  a stated window, for the checks that something does *not* happen.

DDS stays on loopback (`ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`; anything else is refused)
and on the run's `ROS_DOMAIN_ID` (`make test` sets one per run). Without one, a domain is
derived from the process id as the Makefile does, so a bare `pytest` run does not use domain 0.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
import contextlib
from dataclasses import dataclass
import json
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from typing import Any

import rclpy
from rclpy.client import Client
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile

from birotor_node_kit import processes
from birotor_node_kit.processes import ChildProcess, executable_path

LOCALHOST = 'LOCALHOST'


def ensure_test_environment() -> None:
    """Loopback discovery and a domain of this run in os.environ (before any rclpy.init)."""
    range_ = os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', LOCALHOST)
    if range_ != LOCALHOST:
        raise RuntimeError(f'ROS_AUTOMATIC_DISCOVERY_RANGE={range_}: the tests run on '
                           'loopback only (LOCALHOST)')
    os.environ.setdefault('ROS_DOMAIN_ID', str(100 + os.getpid() % 100))


def child_environment(extra: Mapping[str, str] | None = None) -> dict[str, str]:
    """A node subprocess's environment (processes.child_environment) once the test
    environment is checked: loopback discovery and a domain of this run."""
    ensure_test_environment()
    return processes.child_environment(extra)


class NodeProcess(ChildProcess):
    """A node executable run as a subprocess, with the tests' checks; use as a context
    manager (stops it on exit, then removes its output files, keeping their text)."""

    def __init__(self, package: str, executable: str,
                 parameters: Mapping[str, Any] | None = None,
                 ros_arguments: Sequence[str] = (), command: Sequence[str] | None = None,
                 env: Mapping[str, str] | None = None) -> None:
        directory = Path(tempfile.mkdtemp(prefix=f'birotor_{executable}_'))
        env = child_environment(env)
        env.setdefault('ROS_LOG_DIR', str(directory / 'ros_log'))
        if command is None:
            command = [executable_path(package, executable),
                       *processes.ros_arguments(parameters, ros_arguments)]
        super().__init__(f'{package}/{executable}', command, directory / 'stdout.txt',
                         stderr_path=directory / 'stderr.txt', env=env)
        self._directory = directory
        self._final_output: tuple[str, str] | None = None  # kept once the files are gone

    def __enter__(self) -> NodeProcess:
        return self.start()

    def __exit__(self, *_exc) -> None:
        if self.popen is not None:
            ChildProcess.stop(self, signal.SIGINT, 10.0)  # killed after 10 s, no assertion
        if self._final_output is None:
            self._final_output = (self.stdout(), self.stderr())
            shutil.rmtree(self._directory, ignore_errors=True)

    def wait_exit(self, timeout_s: float = 10.0) -> int:
        """Wait for the process to end by itself; its exit code (AssertionError on timeout)."""
        try:
            return self.wait(timeout_s)
        except subprocess.TimeoutExpired:
            raise AssertionError(f'{self.name} still running after {timeout_s} s\n'
                                 f'{self.output_tail()}') from None

    def stop(self, signal_number: int = signal.SIGINT, timeout_s: float = 10.0) -> int:
        """Send the signal (SIGINT: Ctrl-C) and wait for the exit; return the exit code
        (AssertionError when it has not ended after timeout_s; it is then killed)."""
        self.send_signal(signal_number)
        try:
            return self.wait(timeout_s)
        except subprocess.TimeoutExpired:
            super().stop(signal.SIGKILL, timeout_s)
            raise AssertionError(f'{self.name} still running {timeout_s} s after '
                                 f'{signal.Signals(signal_number).name}\n'
                                 f'{self.output_tail()}') from None

    def stdout(self) -> str:
        """Its standard output so far (kept once the files are gone)."""
        return super().stdout() if self._final_output is None else self._final_output[0]

    def stderr(self) -> str:
        """Its standard error so far (kept once the files are gone)."""
        return super().stderr() if self._final_output is None else self._final_output[1]

    def output_tail(self, lines: int = 30) -> str:
        """The last lines of its output, headed by its name."""
        return f'--- output of {self.name} (last {lines} lines) ---\n' + self.tail(lines)

    def wait_for_output(self, text: str, timeout_s: float = 20.0) -> None:
        """Poll stdout and stderr until text shows; AssertionError on timeout or exit."""
        deadline = time.monotonic() + timeout_s
        while text not in self.stdout() + self.stderr():
            if not self.running():
                raise AssertionError(f'waiting for {text!r}: {self.name} ended with exit code '
                                     f'{self.returncode}\n{self.output_tail()}')
            if time.monotonic() > deadline:
                raise AssertionError(f'timed out after {timeout_s} s waiting for {text!r} '
                                     f'from {self.name}\n{self.output_tail()}')
            time.sleep(0.01)

    def assert_exit(self, expected: int, code: int | None = None) -> None:
        """The process ended with `expected` and wrote no Python traceback."""
        code = self.returncode if code is None else code
        assert code == expected, (f'{self.name} exited with {code}, expected {expected}\n'
                                  f'{self.output_tail()}')
        output = self.stdout() + self.stderr()
        assert 'Traceback' not in output, f'{self.name} printed a traceback\n{output}'


@dataclass
class RecordingResult:
    """What a stopped recorder left: exit code, bag folder, recording_stats.json, output."""

    returncode: int
    bag_dir: str
    stats: dict | None
    stdout: str
    stderr: str


class RecorderProcess(ChildProcess):
    """``python -m birotor_tools.record_node`` as a subprocess; :meth:`stop` sends SIGINT and
    returns the result (exit code, recording_stats.json, output)."""

    def __init__(self, output: str, topics: list[str] | None = None, *,
                 compression: str = 'none', use_sim_time: bool = False,
                 extra_params: dict | None = None, env: dict | None = None,
                 python: str | None = None) -> None:
        self.bag_dir = os.path.abspath(output)
        params = {'output': self.bag_dir, 'compression': compression,
                  'use_sim_time': use_sim_time}
        if topics:
            params['topics'] = list(topics)
        params.update(extra_params or {})
        self._directory = tempfile.mkdtemp(prefix='birotor_recorder_')
        super().__init__('recorder', [python or sys.executable, '-m', 'birotor_tools.record_node',
                                      *processes.ros_arguments(params)],
                         Path(self._directory) / 'stdout.txt',
                         stderr_path=Path(self._directory) / 'stderr.txt',
                         env=child_environment(env))
        self.start()

    def wait_started(self, timeout: float = 15.0) -> bool:
        """True once the bag file exists (the recorder runs); False if it died or timed out."""
        mcap = os.path.join(self.bag_dir, os.path.basename(self.bag_dir) + '_0.mcap')
        return self._poll(lambda: os.path.exists(mcap), timeout)

    def wait_subscribed(self, topics: list[str], timeout: float = 15.0) -> bool:
        """True once the recorder has subscribed to every one of ``topics`` (from its log)."""
        wanted = {t if t.startswith('/') else '/' + t for t in topics}
        return self._poll(lambda: all(f'subscribed to {t} [' in self.stderr() for t in wanted),
                          timeout)

    def _poll(self, condition, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if not self.running():
                return False
            if condition():
                return True
            time.sleep(0.02)
        return False

    def stop(self, timeout: float = 20.0, sig: int = signal.SIGINT) -> RecordingResult:
        """Stop the recorder with ``sig`` (SIGINT or SIGTERM) and collect its result."""
        code = super().stop(sig, timeout)
        out, err = self.stdout(), self.stderr()
        shutil.rmtree(self._directory, ignore_errors=True)
        stats = None
        from birotor_tools import bag_format
        stats_path = os.path.join(self.bag_dir, bag_format.STATS_FILE)
        if os.path.exists(stats_path):
            with open(stats_path, encoding='utf-8') as f:
                stats = json.load(f)
        return RecordingResult(code, self.bag_dir, stats, out, err)

    def kill(self) -> RecordingResult:
        """SIGKILL (crash simulation); the bag is left as the crash leaves it."""
        return self.stop(timeout=10.0, sig=signal.SIGKILL)

    def __enter__(self) -> RecorderProcess:
        return self

    def __exit__(self, *_exc) -> None:
        """A recorder still running when the block ends (a failed test) is killed."""
        if self.running():
            self.kill()


@contextlib.contextmanager
def in_process_node(node_class: Callable[..., Node], **parameters: Any) -> Iterator[Node]:
    """A node of ``node_class`` in this process, in a Context of its own, not spun.

    For white-box tests that call a node's callbacks directly (a birotor node takes rclpy's
    node options). Destroyed and its Context shut down on exit.
    """
    ensure_test_environment()
    context = Context()
    rclpy.init(context=context)
    node = None
    try:
        node = node_class(context=context, parameter_overrides=[
            Parameter(name, value=value) for name, value in parameters.items()])
        yield node
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.shutdown(context=context)


class Inbox(list):
    """The messages a subscription received, in order; `.subscription` is the subscription."""

    subscription: Any = None


class RosTestNode:
    """The test's Context, node and executor; a context manager that tears down in reverse.

    after: node processes to wait for first, until each has logged `ready_text` (the nodes
    log '<name> ready: ...' once their endpoints exist). Joining after them matters: a
    participant that joins a running one is matched in about 0.1 s here, while one that
    starts after the test's participant was often matched only at Fast DDS's next periodic
    announcement, about 3 s later (measured on this machine, UDP and shared memory alike).
    """

    def __init__(self, name: str = 'birotor_test', parameter_overrides: Iterable = (),
                 after: Sequence[NodeProcess] = (), ready_text: str = 'ready:') -> None:
        ensure_test_environment()
        for process in after:
            process.wait_for_output(ready_text)
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = Node(name, context=self.context,
                         parameter_overrides=list(parameter_overrides))
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def __enter__(self) -> RosTestNode:
        return self

    def __exit__(self, *_exc) -> None:
        self.close()

    def close(self) -> None:
        """Destroy the node and shut its context down."""
        if self.context is None:
            return
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)
        self.context = None

    # ---- endpoints ------------------------------------------------------------------------
    def collect(self, message_type: type, topic: str, qos: QoSProfile | int) -> Inbox:
        """Subscribe; every message received is appended to the returned Inbox (a list)."""
        inbox = Inbox()
        inbox.subscription = self.node.create_subscription(message_type, topic, inbox.append,
                                                           qos)
        return inbox

    # ---- waiting --------------------------------------------------------------------------
    def wait_for(self, condition: Callable[[], bool], timeout_s: float, what: str,
                 processes: Sequence[NodeProcess] = ()) -> None:
        """Spin until condition() is true; AssertionError after timeout_s (s, wall time).

        A process of `processes` that ends meanwhile fails the wait at once, with its output.
        """
        deadline = time.monotonic() + timeout_s
        while True:
            if condition():
                return
            for process in processes:
                if not process.running():
                    raise AssertionError(
                        f'waiting for {what}: {process.name} ended with exit code '
                        f'{process.returncode}\n{process.output_tail()}')
            if time.monotonic() > deadline:
                tails = '\n'.join(p.output_tail() for p in processes)
                raise AssertionError(f'timed out after {timeout_s} s waiting for {what}\n{tails}')
            self.executor.spin_once(timeout_sec=0.005)

    def observe(self, duration_s: float) -> None:
        """Spin for duration_s (s): the window of a check that something does NOT happen."""
        deadline = time.monotonic() + duration_s
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.005)

    def wait_for_subscribers(self, publisher, count: int = 1, timeout_s: float = 10.0,
                             processes: Sequence[NodeProcess] = ()) -> None:
        """Until `count` subscriptions match publisher (messages sent before are lost)."""
        self.wait_for(lambda: publisher.get_subscription_count() >= count, timeout_s,
                      f'{count} subscriber(s) on {publisher.topic_name}', processes)

    def wait_for_publishers(self, subscription, count: int = 1, timeout_s: float = 10.0,
                            processes: Sequence[NodeProcess] = ()) -> None:
        """Until `count` publishers match subscription."""
        self.wait_for(lambda: subscription.get_publisher_count() >= count, timeout_s,
                      f'{count} publisher(s) on {subscription.topic_name}', processes)

    def call(self, client: Client, request: Any, timeout_s: float = 10.0,
             processes: Sequence[NodeProcess] = ()) -> Any:
        """Call a service once it is available; the response."""
        self.wait_for(client.service_is_ready, timeout_s, f'service {client.srv_name}',
                      processes)
        future = client.call_async(request)
        self.wait_for(future.done, timeout_s, f'response of {client.srv_name}', processes)
        return future.result()
