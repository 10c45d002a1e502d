"""Node plumbing shared by the birotor nodes: parameter tables and the Jazzy main().

Parameters follow the generate_parameter_library pattern: one table per node
(birotor_node_kit.parameters, ROS-free), each entry with name, default, description, unit and
valid range; every parameter is declared with a ParameterDescriptor and validated in one
place, and a bad value is refused with its name and its range.
"""

from __future__ import annotations

import collections
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
import contextlib
import difflib
import os
import sys
import threading
import time
from typing import Any

from rcl_interfaces.srv import SetParameters
import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.client import Client
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter

from birotor_node_kit.executor import make_executor
from birotor_node_kit.parameters import ParameterError, ParameterSpec
from birotor_node_kit.stamps import NS_PER_S, stamp_problem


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


#: Overrides a node may be given without declaring them: rclpy declares `qos_overrides.*`
#: only for the publishers and subscriptions that opt in, when they are created.
_RCLPY_OWNED_PREFIXES = ('qos_overrides.',)


def unknown_overrides(node: Node, shared: Iterable[str] = ()) -> list[str]:
    """Names of the parameter overrides given to node that it never declared.

    rclpy takes any name from a params file or `-p name:=value` and ignores the ones nobody
    declares, so a misspelled gain would fly with its default. Call after the node declared
    its table. `shared`: names of a file that several nodes read in part (the vehicle file,
    section `/**`), accepted from a node that does not declare them; rclpy's own names
    (`use_sim_time`, ...) are declared by rclpy and so known.
    """
    accepted = set(shared)
    # rclpy keeps the overrides in a private field only (Jazzy has no public getter).
    return sorted(name for name in node._parameter_overrides
                  if not node.has_parameter(name) and name not in accepted
                  and not name.startswith(_RCLPY_OWNED_PREFIXES))


def refuse_unknown_overrides(nodes: Sequence[Node]) -> None:
    """ParameterError naming the first node's overrides that no node of the process declares.

    Nodes composed in one process share the process's `-p name:=value` overrides, so a name
    one of them declares is not unknown to the others (see unknown_overrides).
    """
    from birotor_node_kit.shared_parameters import VEHICLE_PARAMETER_NAMES
    declared = {name for node in nodes for name in node._parameters}
    for node in nodes:
        unknown = unknown_overrides(node, VEHICLE_PARAMETER_NAMES | declared)
        if not unknown:
            continue
        known = [name for name in node._parameters
                 if not name.startswith(_RCLPY_OWNED_PREFIXES)]
        named = []
        for name in unknown:
            close = difflib.get_close_matches(name, known, n=1, cutoff=0.8)
            hint = f" (did you mean {' or '.join(repr(c) for c in close)}?)" if close else ''
            named.append(f"'{name}'{hint}")
        raise ParameterError(f"unknown parameter(s) for node '{node.get_name()}': "
                             + ', '.join(named) + ' (rclpy would ignore it and use the default)')


class StampCheck:
    """Refuses received stamps not plausible against the node's clock (stamps.stamp_problem).

    On sim time only: a node on the wall clock cannot compare it with the graph's sim-time
    stamps (uses_sim_time warns about that, and the sim-time watchdogs are off as well).
    Each refusal is counted and logged, throttled to one line a second.
    """

    def __init__(self, node: Node, values: Mapping[str, Any]) -> None:
        self._node = node
        self._lead_ns = round(values['stamp_max_lead_s'] * NS_PER_S)
        self._lag_ns = round(values['stamp_max_lag_s'] * NS_PER_S)
        self._enabled = bool(node.get_parameter('use_sim_time').value)
        self.refused = 0

    def refuses(self, stamp_ns: int, what: str, ahead_by_design_ns: int = 0) -> bool:
        """True (and one throttled log line) if the stamp must not be stepped on.

        ahead_by_design_ns: how far ahead the sender stamps by design (the heartbeat's
        lookahead), allowed on top of stamp_max_lead_s.
        """
        if not self._enabled:
            return False
        problem = stamp_problem(stamp_ns, self._node.get_clock().now().nanoseconds,
                                self._lead_ns + ahead_by_design_ns, self._lag_ns, what)
        if problem is None:
            return False
        self.refused += 1
        self._node.get_logger().error(f'{problem}: refused ({self.refused} so far)',
                                      throttle_duration_sec=1.0)
        return True


def call_service(client: Client, request: Any, spin: Callable[[], None], timeout_s: float,
                 check: Callable[[], None] | None = None) -> Any:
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
    each with one clear line instead of a traceback. A parameter given to the node that it
    does not declare (a typo in a params file) is a ParameterError too.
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
        refuse_unknown_overrides(nodes)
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
def _profiled(nodes: Sequence[Node]) -> Iterator[None]:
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
        'with --ros-args -p use_sim_time:=true (the sim-time watchdogs and the checks of '
        'received stamps against the clock are off until then)')
    return False
