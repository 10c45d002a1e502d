"""Node executables as child processes: the one wrapper the launcher and the tests use.

A :class:`ChildProcess` is a command (usually ``<prefix>/lib/<package>/<executable>
--ros-args ...``, what ``ros2 run`` starts) with its output in files that can be read while it
runs (no pipe can fill up and block the child), stopped with a signal and, when that is not
enough, killed. The launcher adds its CPU pinning and the end-with-the-parent request through
``preexec``; the tests add their assertions on top (test_support/birotor_testing.py).

No rclpy here: the launcher's supervision, the bag tools and the tests start nodes without
importing ROS themselves.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
import os
from pathlib import Path
import signal
import subprocess
from typing import Any, BinaryIO


def reset_signals_in_child() -> None:
    """preexec_fn for node processes: default, unblocked SIGINT and SIGTERM.

    A child inherits its parent's blocked-signal mask and ignored signals across exec. A
    parent that ran rclpy in-process (a test, the launcher's own node) can have SIGINT
    blocked, and a node started from it would then never see Ctrl-C.
    """
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def executable_path(package: str, executable: str) -> str:
    """``<prefix>/lib/<package>/<executable>``, the lookup of ``ros2 run``.

    Raises FileNotFoundError naming the path when it is not there (the workspace not built).
    """
    from ament_index_python.packages import get_package_prefix

    path = Path(get_package_prefix(package)) / 'lib' / package / executable
    if not os.access(path, os.X_OK):
        raise FileNotFoundError(f'executable {path} not found (run make setup)')
    return str(path)


def child_environment(extra: Mapping[str, str] | None = None) -> dict[str, str]:
    """A node's environment: this process's, loopback-only discovery unless another range is
    set, and unbuffered output (its log readable while it runs); ``extra`` on top."""
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = env.get('ROS_AUTOMATIC_DISCOVERY_RANGE') or \
        'LOCALHOST'
    env['RCUTILS_LOGGING_BUFFERED_STREAM'] = '0'
    env['PYTHONUNBUFFERED'] = '1'
    env.update(extra or {})
    return env


def parameter_text(value: Any) -> str:
    """A parameter value as ``-p name:=value`` reads it (YAML): 1.0 stays a double, the items
    of a list of strings stay strings."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(f"'{v}'" if isinstance(v, str) else parameter_text(v)
                               for v in value) + ']'
    return str(value)


def ros_arguments(parameters: Mapping[str, Any] | None = None,
                  extra: Sequence[str] = ()) -> list[str]:
    """``--ros-args -p name:=value ...`` for ``parameters``, then ``extra``."""
    arguments = ['--ros-args']
    for name, value in (parameters or {}).items():
        arguments += ['-p', f'{name}:={parameter_text(value)}']
    return arguments + list(extra)


def cpu_seconds(pid: int) -> float | None:
    """User + system CPU time of a running process (Linux /proc), None elsewhere."""
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')
    except (OSError, ValueError, IndexError):
        return None


class ChildProcess:
    """A command run as a child process, its output in files.

    name: how messages call it. stdout_path: where its standard output goes; stderr_path:
    where its standard error goes (None: into stdout_path too, one log). env: the whole
    environment (None: :func:`child_environment`). preexec: run in the child between fork and
    exec (default :func:`reset_signals_in_child`). new_session: the child in a session of its
    own, so that a Ctrl-C in the terminal reaches only the parent, which stops its children in
    its own order.
    """

    def __init__(self, name: str, command: Sequence[str], stdout_path: Path, *,
                 stderr_path: Path | None = None, env: Mapping[str, str] | None = None,
                 preexec: Callable[[], None] | None = reset_signals_in_child,
                 new_session: bool = False) -> None:
        self.name = name
        self.command = list(command)
        self.stdout_path = Path(stdout_path)
        self.stderr_path = None if stderr_path is None else Path(stderr_path)
        self.env = dict(env) if env is not None else child_environment()
        self.preexec = preexec
        self.new_session = new_session
        self.popen: subprocess.Popen | None = None

    def start(self) -> ChildProcess:
        """Start the command (once); returns self."""
        if self.popen is not None:
            raise RuntimeError(f'{self.name} was already started')
        with open(self.stdout_path, 'wb') as stdout:
            if self.stderr_path is None:
                self.popen = self._popen(stdout, subprocess.STDOUT)
            else:
                with open(self.stderr_path, 'wb') as stderr:
                    self.popen = self._popen(stdout, stderr)
        return self

    def _popen(self, stdout: BinaryIO, stderr: BinaryIO | int) -> subprocess.Popen:
        return subprocess.Popen(self.command, stdout=stdout, stderr=stderr,
                                stdin=subprocess.DEVNULL, env=self.env,
                                preexec_fn=self.preexec, start_new_session=self.new_session)

    @property
    def pid(self) -> int:
        """The child's process id (RuntimeError before start)."""
        return self._started().pid

    @property
    def returncode(self) -> int | None:
        """The exit code once the child has ended (negative: the signal), else None."""
        return None if self.popen is None else self.popen.poll()

    def running(self) -> bool:
        """True between start and the child's end."""
        return self.popen is not None and self.popen.poll() is None

    def send_signal(self, signal_number: int) -> None:
        """Send a signal if the child still runs."""
        if self.running():
            self._started().send_signal(signal_number)

    def wait(self, timeout_s: float | None = None) -> int:
        """Wait for the end; the exit code (subprocess.TimeoutExpired after timeout_s)."""
        return self._started().wait(timeout=timeout_s)

    def stop(self, signal_number: int = signal.SIGINT, timeout_s: float = 10.0) -> int:
        """Send the signal (SIGINT: Ctrl-C), wait up to timeout_s, then SIGKILL; the exit
        code."""
        self.send_signal(signal_number)
        try:
            return self.wait(timeout_s)
        except subprocess.TimeoutExpired:
            self._started().kill()
            return self.wait()

    def stdout(self) -> str:
        """What the child wrote to its standard output (and its error, when merged)."""
        return _read(self.stdout_path)

    def stderr(self) -> str:
        """What the child wrote to its standard error ('' when merged into stdout)."""
        return '' if self.stderr_path is None else _read(self.stderr_path)

    def tail(self, lines: int = 15) -> str:
        """The last lines of its output, indented, for an error message."""
        text = (self.stdout() + self.stderr()).splitlines()
        return '\n'.join('    ' + line for line in text[-lines:]) if text else '(no output)'

    def _started(self) -> subprocess.Popen:
        if self.popen is None:
            raise RuntimeError(f'{self.name} was never started')
        return self.popen


def _read(path: Path) -> str:
    try:
        return path.read_text(errors='replace')
    except OSError:
        return ''
