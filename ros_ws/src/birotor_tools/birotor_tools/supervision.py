"""Process supervision of a graph run: start the nodes, notice one that ends, stop them all.

Every node is its own process, the same executable ``ros2 run`` starts
(birotor_node_kit.processes.ChildProcess), in a session of its own and told by the kernel to
end with the launcher (SIGTERM when it dies, even by SIGKILL: lifeline.py), pinned to the CPUs
cpu_placement.py planned. A node that exits ends the run at once (:func:`check_alive`); at the
end every process is stopped with SIGINT, then SIGTERM, then SIGKILL (:func:`stop_processes`),
leaving none behind.

Ctrl-C and SIGTERM only set :data:`STOP_REQUESTED`, and every wait of the run checks it (a
stop follows within one 50 ms poll). A KeyboardInterrupt raised by the handler could land
anywhere, and did: inside rclpy's C++ (a take then fails with "Unable to convert call
argument"), inside Python's at-fork callbacks (printed as "Exception ignored in _releaseLock"
and dropped), inside Popen after the fork (the Popen object, and with it the node, lost), or
in the middle of stopping the nodes. Only while the summary and report are written
(:data:`INTERRUPTIBLE`: plain Python, no rclpy) does the handler raise KeyboardInterrupt at
once.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time

from birotor_node_kit.processes import (
    ChildProcess,
    child_environment,
    cpu_seconds,
    executable_path,
    reset_signals_in_child,
)
from birotor_tools.cpu_placement import affinity_preexec
from birotor_tools.lifeline import die_with_parent

#: The executable (package, name) of each process a run can start.
EXECUTABLES = {
    'simulator': ('birotor_sim', 'simulator'),
    'mode_manager': ('birotor_control', 'mode_manager'),
    'planner': ('birotor_planner', 'planner'),
    'controller': ('birotor_control', 'controller'),
    'recorder': ('birotor_tools', 'record'),
    'flight_software': ('birotor_tools', 'container'),
    'foxglove_bridge': ('birotor_tools', 'foxglove_bridge'),
}

#: The failure of a run stopped by Ctrl-C (SIGINT) or SIGTERM.
INTERRUPTED = 'interrupted (Ctrl-C)'

STOP_REQUESTED = threading.Event()
INTERRUPTIBLE = threading.Event()


def on_stop_signal(_signal_number: int, _frame: object) -> None:
    """The SIGINT / SIGTERM handler of a run (see the module's docstring)."""
    STOP_REQUESTED.set()
    if INTERRUPTIBLE.is_set():
        raise KeyboardInterrupt


def install_stop_handlers() -> None:
    """Clear a previous stop request and take SIGINT and SIGTERM (main thread only)."""
    STOP_REQUESTED.clear()
    for signal_number in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signal_number, on_stop_signal)


class LaunchError(RuntimeError):
    """The run could not be carried out (a node died, a timeout); the message says why."""


class NodeExitedError(LaunchError):
    """A node ended before the run did (its log's tail is printed once, with the others')."""

    def __init__(self, name: str, code: int) -> None:
        super().__init__(f'{name} exited early with code {code}')
        self.name = name


def start_node(name: str, arguments: Sequence[str], log_path: Path,
               cpus: frozenset[int] | None = None) -> ChildProcess:
    """Start one of :data:`EXECUTABLES`, its output in log_path, pinned to ``cpus`` (None: the
    launcher's CPUs), ending with the launcher."""
    package, exe = EXECUTABLES[name]
    try:
        command = [executable_path(package, exe), *arguments]
    except FileNotFoundError as error:
        raise LaunchError(str(error)) from None
    return ChildProcess(name, command, log_path, env=child_environment(), new_session=True,
                        preexec=affinity_preexec(cpus, die_with_parent(
                            then=reset_signals_in_child))).start()


def check_alive(processes: Sequence[ChildProcess]) -> None:
    """Raise KeyboardInterrupt if a stop was asked, NodeExitedError if a node has ended."""
    if STOP_REQUESTED.is_set():
        raise KeyboardInterrupt
    for process in processes:
        code = process.returncode
        if code is not None:
            raise NodeExitedError(process.name, code)


def wait_for(condition: Callable[[], bool], timeout_s: float, what: str,
             processes: Sequence[ChildProcess]) -> None:
    """Poll ``condition`` every 50 ms while every process runs; LaunchError after timeout_s."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        check_alive(processes)
        if time.monotonic() > deadline:
            raise LaunchError(f'timed out after {timeout_s:g} s waiting for {what}')
        time.sleep(0.05)


def stop_processes(processes: Sequence[ChildProcess],
                   grace_s: float = 20.0) -> tuple[dict[str, int], list[str]]:
    """SIGINT every process (reverse start order), SIGTERM after grace_s / 2, SIGKILL after
    grace_s; the exit codes, and the processes that needed more than SIGINT (a node must end
    on Ctrl-C: the summary reports them)."""
    usage = {p.name: cpu_seconds(p.pid) for p in processes if p.running()}
    if usage:
        print('launcher: CPU time per process: ' + ', '.join(
            f'{name} {seconds:.1f} s' for name, seconds in usage.items() if seconds is not None),
            flush=True)
    for process in reversed(processes):
        process.send_signal(signal.SIGINT)
    codes: dict[str, int] = {}
    unclean: list[str] = []
    for signal_number, wait_s in ((signal.SIGTERM, grace_s / 2), (signal.SIGKILL, grace_s / 2)):
        deadline = time.monotonic() + wait_s
        for process in reversed(processes):
            if process.name in codes:
                continue
            try:
                codes[process.name] = process.wait(max(0.05, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                continue
        for process in processes:
            if process.name not in codes and process.running():
                unclean.append(process.name)
                print(f'launcher: {process.name} still running after SIGINT: sending '
                      f'{signal.Signals(signal_number).name}', file=sys.stderr)
                process.send_signal(signal_number)
    for process in processes:
        if process.name not in codes:
            codes[process.name] = process.wait()
    return codes, sorted(set(unclean))
