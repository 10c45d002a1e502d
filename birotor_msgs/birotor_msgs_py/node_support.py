"""Node plumbing shared by the birotor nodes: parameter tables and the Jazzy main().

Parameters follow the generate_parameter_library pattern: one table per node
(birotor_msgs_py.parameters, ROS-free), each entry with name, default, description, unit and
valid range; every parameter is declared with a ParameterDescriptor and validated in one
place, and a bad value is refused with its name and its range.
"""

from __future__ import annotations

import collections
from collections.abc import Callable, Iterable, Mapping, Sequence
import contextlib
import os
import sys
import threading
import time
from typing import Any

from rcl_interfaces.srv import SetParameters
import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter

from birotor_msgs_py.executor import make_executor
from birotor_msgs_py.parameters import (  # noqa: F401 - the nodes import them from here too
    ParameterError,
    ParameterSpec,
    dataclass_parameter_table,
    section,
)


def declare_parameters(node: Node, table: Iterable[ParameterSpec]) -> dict[str, Any]:
    """Declare every parameter of the table on node; return {name: validated value}.

    Integers given where a float is declared are accepted (YAML writes 1 for 1.0).
    """
    values: dict[str, Any] = {}
    for spec in table:
        try:
            parameter = node.declare_parameter(spec.name, spec.default, spec.descriptor())
        except rclpy.exceptions.InvalidParameterTypeException as error:
            raise ParameterError(
                f"parameter '{spec.name}' has the wrong type ({error}); expected "
                f'{type(spec.default).__name__}, valid: {spec.range_text()}') from None
        except rclpy.exceptions.InvalidParameterValueException as error:
            raise ParameterError(
                f"parameter '{spec.name}': {error}; valid: {spec.range_text()}") from None
        value = parameter.value
        if isinstance(spec.default, float) and isinstance(value, int):
            value = float(value)
        if isinstance(spec.default, list) and spec.default and isinstance(spec.default[0], float):
            value = [float(v) for v in value]
        values[spec.name] = spec.validate(list(value) if isinstance(value, (list, tuple))
                                          or hasattr(value, 'tolist') else value)
    return values


def call_service(client, request, spin: Callable[[], None], timeout_s: float,
                 check: Callable[[], None] | None = None):
    """Call a service once it is available and wait for its answer; the response.

    ``spin()`` spins the client's node briefly (the caller's executor); ``check()``, if
    given, runs every round and may raise (a process that died, a stop asked). Both waits
    share ``timeout_s``; TimeoutError says which one ran out.
    """
    deadline = time.monotonic() + timeout_s

    def wait(condition: Callable[[], bool], what: str) -> None:
        while not condition():
            if check is not None:
                check()
            if time.monotonic() > deadline:
                raise TimeoutError(f'timed out after {timeout_s:g} s waiting for {what}')
            spin()
    wait(client.service_is_ready, f'service {client.srv_name}')
    future = client.call_async(request)
    wait(future.done, f'the answer of {client.srv_name}')
    return future.result()


def set_parameters_request(values: Mapping[str, Any]) -> SetParameters.Request:
    """A request for another node's ``<node>/set_parameters`` service (rcl_interfaces).

    What `ros2 param set` sends; here for the launcher and the tests, since ros2cli is not on
    PyPI. The node's on-set callback may still refuse a value: see set_parameters_refusal.
    """
    request = SetParameters.Request()
    request.parameters = [Parameter(name, value=value).to_parameter_msg()
                          for name, value in values.items()]
    return request


def set_parameters_refusal(response: SetParameters.Response | None) -> str | None:
    """None if every value of a set_parameters call was taken, else why not (one line)."""
    if response is None:
        return 'no response'
    refused = [result.reason or 'refused' for result in response.results
               if not result.successful]
    return '; '.join(refused) if refused else None


def spin_node(make_node: Callable[[], Node], args: Sequence[str] | None = None) -> int:
    """The Jazzy main(): init, spin, quiet exit on Ctrl-C / SIGTERM, clean shutdown.

    A ParameterError ends the process with exit code 2, a FatalNodeError with exit code 3,
    each with one clear line instead of a traceback.
    """
    return spin_nodes([make_node], args)


def spin_nodes(make_nodes: Sequence[Callable[[], Node]],
               args: Sequence[str] | None = None) -> int:
    """spin_node for several nodes in one process and one executor (manual composition).

    The nodes are made in order and spun together; the exit code and the shutdown handling
    are spin_node's. `--params-file` arguments apply to every node, each reading the section
    of its own name.
    """
    rclpy.init(args=args)
    nodes: list[Node] = []
    code = 0
    try:
        executor = make_executor()
        for make_node in make_nodes:
            nodes.append(make_node())
            executor.add_node(nodes[-1])
        with _profiled(nodes):
            executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ParameterError as error:
        print(f'[FATAL] invalid configuration: {error}', file=sys.stderr, flush=True)
        code = 2
    except FatalNodeError as error:
        print(f'[FATAL] {error}', file=sys.stderr, flush=True)
        code = 3
    except Exception:
        # SIGINT/SIGTERM shut the context down while the executor was inside a callback or
        # a take: rclpy then raises from the middle of it (RCLError "context is invalid",
        # RuntimeError from a take), sometimes just before the context reads as shut down.
        # If the context goes down within half a second, it was the shutdown, not an error;
        # anything raised while the context stays up is re-raised.
        deadline = time.monotonic() + 0.5
        while rclpy.ok() and time.monotonic() < deadline:
            time.sleep(0.01)
        if rclpy.ok():
            raise
    finally:
        _exit_if_shutdown_hangs(code)
        if nodes and hasattr(executor, 'wake_count'):
            log_at_exit(nodes[0], f'executor: {executor.wake_count} wake-ups, '
                        f'{executor.callbacks_run} callbacks')
        try:
            for node in reversed(nodes):
                node.destroy_node()
            rclpy.try_shutdown()
        except RCLError:
            # A second signal's handler shut the context down between our check and our
            # shutdown ("rcl_shutdown already called"): already done, not an error.
            pass
        except KeyboardInterrupt:
            pass  # Ctrl-C during the teardown: the process ends anyway, quietly
    return code


#: Steps kept for the timing statistics a node logs at exit (17 min at 100 Hz), so that a
#: node left running for hours does not grow without bound.
TIMING_SAMPLES = 100_000


def timing_samples() -> collections.deque:
    """A bounded buffer of the last TIMING_SAMPLES timings [s]."""
    return collections.deque(maxlen=TIMING_SAMPLES)


def log_at_exit(node: Node, text: str) -> None:
    """Log a closing line (statistics in destroy_node) without the rosout error.

    After Ctrl-C the context is already shut down when destroy_node runs; rclpy's logger then
    still prints the line but also 'Failed to publish log message to rosout'. Once the
    context is down the line goes to stderr in the same format, stamped with the wall clock.
    """
    if node.context.ok():
        node.get_logger().info(text)
    else:
        print(f'[INFO] [{time.time():.9f}] [{node.get_name()}]: {text}', file=sys.stderr,
              flush=True)


PROFILE_ENV = 'BIROTOR_PROFILE_DIR'


@contextlib.contextmanager
def _profiled(nodes: Sequence[Node]):
    """With BIROTOR_PROFILE_DIR set, cProfile the spin into DIR/<node names>.prof.

    For finding where a node's time goes (python -m pstats DIR/controller.prof); the
    profiler itself slows the node down, so never benchmark with it.
    """
    directory = os.environ.get(PROFILE_ENV)
    if not directory:
        yield
        return
    import cProfile
    profiler = cProfile.Profile()
    profiler.enable()
    try:
        yield
    finally:
        profiler.disable()
        os.makedirs(directory, exist_ok=True)
        name = '+'.join(node.get_name() for node in nodes)
        profiler.dump_stats(os.path.join(directory, f'{name}.prof'))


SHUTDOWN_GRACE_S = 5.0


def _exit_if_shutdown_hangs(code: int) -> None:
    """Guard the middleware's teardown: end the process if it has not ended in a while.

    Under heavy load we saw a node's DDS teardown not return after Ctrl-C (twice in many
    runs). A node must end on Ctrl-C, so a daemon timer ends the process with its exit code
    if destroy_node / shutdown take longer than SHUTDOWN_GRACE_S, and says so.
    """
    def force_exit() -> None:
        print(f'[WARN] shutdown did not finish within {SHUTDOWN_GRACE_S:g} s: exiting',
              file=sys.stderr, flush=True)
        os._exit(code)
    timer = threading.Timer(SHUTDOWN_GRACE_S, force_exit)
    timer.daemon = True
    timer.start()


class FatalNodeError(RuntimeError):
    """Raised in a callback when the node cannot go on (e.g. a lock-step timeout).

    spin_node() logs it and ends the process with exit code 3, so a launcher watching the
    process sees the failure instead of a hang.
    """


def uses_sim_time(node: Node) -> bool:
    """True when the node runs on the simulator's /clock; else one warning why it should.

    The graph's stamps are sim time. A flight-software node on the wall clock would compare
    wall time with sim-time stamps in its watchdogs, so those watchdogs are left off then.
    """
    if node.get_parameter('use_sim_time').value:
        return True
    node.get_logger().warning(
        "use_sim_time is false but the graph is stamped with the simulator's /clock: run "
        'with --ros-args -p use_sim_time:=true (the sim-time watchdogs are off until then)')
    return False


def reset_signals_in_child() -> None:
    """preexec_fn for node processes: default, unblocked SIGINT and SIGTERM.

    A child inherits its parent's blocked-signal mask and ignored signals across exec. A
    parent that ran rclpy in-process (a test, the launcher's own node) can have SIGINT
    blocked, and a node started from it would then never see Ctrl-C.
    """
    import signal
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
