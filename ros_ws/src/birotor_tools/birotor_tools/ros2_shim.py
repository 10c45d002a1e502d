"""A minimal `ros2` command for environments without ros2cli (the PyPI Jazzy wheels).

ros2cli is not published on PyPI, so the bootstrap installs this as `.venv/bin/ros2` only
where the real one is missing. It supports what running and watching the birotor nodes by
hand needs:

    ros2 run <package> <executable> [args...]     (same lookup as ros2cli: <prefix>/lib/<pkg>)
    ros2 pkg prefix <package>
    ros2 topic list [-t]
    ros2 topic echo <topic> [--once] [--no-arr]
    ros2 topic hz <topic> [--window N]
    ros2 topic pub [-r RATE] [-1 | --once] [-t TIMES] [-w N] <topic> <type> [values]
    ros2 service call <service> <type> [values] [-r RATE]
    ros2 param get <node> <name>
    ros2 param set <node> <name> <value>          (value as YAML, as ros2cli reads it)

``values`` is YAML, as ros2cli reads it (``"{motor: 2, effectiveness: 0.0, delay: 0.0}"``,
nested fields as nested mappings); a field the type does not have, or a value it cannot
take, is an error naming the field. Types are written ``pkg/msg/Type`` or ``pkg/srv/Type``
(``pkg/Type`` too), any installed interface package. ``echo`` prints valid YAML, one document
per message, with the name of a constant after an integer field whose value is one of the
field's constants (``mode: 0  # MODE_NOMINAL``); a closed pipe (``| head``) ends it quietly.

Every other subcommand says it is not available here. With a real Jazzy install sourced, the
real ros2cli is used instead and this file is never run.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
import math
import os
from pathlib import Path
import sys
import time
from typing import TYPE_CHECKING, Any, TypeVar

if TYPE_CHECKING:  # imported where used: `ros2 run` and `ros2 pkg` start without rclpy
    from rclpy.node import Node
    from rclpy.qos import QoSProfile

SUPPORTED = ('run, pkg prefix, topic list, topic echo, topic hz, topic pub, service call, '
             'param get, param set')
NOT_AVAILABLE = (
    'bag', 'launch', 'node', 'action', 'interface', 'doctor', 'daemon',
    'lifecycle', 'multicast', 'security', 'component', 'wtf',
)

#: A generated ROS message, request or response (they share no base class).
RosMessage = Any
_Message = TypeVar('_Message')


def _fail(message: str, code: int = 1) -> int:
    print(f'ros2: {message}', file=sys.stderr)
    return code


def _package_prefix(package: str) -> Path:
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix
    try:
        return Path(get_package_prefix(package))
    except PackageNotFoundError:
        raise LookupError(f"package '{package}' not found (is ros_ws/env.sh sourced?)") from None


def cmd_run(package: str, executable: str, args: list[str]) -> int:
    """Replace this process with <prefix>/lib/<package>/<executable>, as ros2cli does."""
    try:
        prefix = _package_prefix(package)
    except LookupError as error:
        return _fail(str(error))
    path = prefix / 'lib' / package / executable
    if not path.is_file() or not os.access(path, os.X_OK):
        lib = prefix / 'lib' / package
        found = sorted(p.name for p in lib.iterdir()) if lib.is_dir() else []
        return _fail(f"no executable '{executable}' in package '{package}'"
                     f" (available: {', '.join(found) or 'none'})")
    os.execv(str(path), [str(path), *args])
    return 0  # not reached


def _with_node(work: Callable[[Node], int]) -> int:
    """Run work(node) in a short-lived node; quiet on Ctrl-C."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    rclpy.init()
    node = rclpy.create_node(f'ros2cli_shim_{os.getpid()}')
    try:
        return work(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def _wait_for_graph(node: Node, seconds: float = 1.5) -> list[tuple[str, list[str]]]:
    import rclpy
    deadline = time.monotonic() + seconds
    topics = node.get_topic_names_and_types()
    while time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
        topics = node.get_topic_names_and_types()
    return topics


def cmd_topic_list(show_types: bool) -> int:
    """``ros2 topic list [-t]``."""
    def work(node: Node) -> int:
        for name, types in sorted(_wait_for_graph(node)):
            print(f"{name} [{', '.join(types)}]" if show_types else name)
        return 0
    return _with_node(work)


def _resolve(node: Node, topic: str, timeout_s: float = 5.0) -> tuple[type, QoSProfile]:
    """Wait for a publisher of topic; return (message class, QoS matching the publishers)."""
    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    deadline = time.monotonic() + timeout_s
    while True:
        infos = node.get_publishers_info_by_topic(topic)
        if infos:
            break
        if time.monotonic() > deadline:
            raise LookupError(f"no publisher on '{topic}' after {timeout_s:.0f} s")
        rclpy.spin_once(node, timeout_sec=0.1)
    message_class = interface_class(infos[0].topic_type, 'msg')
    reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
    latched = all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
    qos = QoSProfile(
        depth=10,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
    return message_class, qos


def message_to_yaml(message: RosMessage, indent: int = 0, no_arrays: bool = False) -> str:
    """Render a ROS message as YAML, as `ros2 topic echo` does: a mapping per message, a
    block sequence per array of messages, a flow sequence per array of numbers, and the
    constant's name as a comment after an integer that has one (``constant_name``)."""
    lines = []
    pad = '  ' * indent
    for field in message.get_fields_and_field_types():
        value = getattr(message, field)
        if hasattr(value, 'get_fields_and_field_types'):
            body = message_to_yaml(value, indent + 1, no_arrays)
            lines.append(f'{pad}{field}:' + (f'\n{body}' if body else ' {}'))
        elif isinstance(value, (list, tuple, bytes)) or hasattr(value, 'tolist'):
            items = list(value.tolist() if hasattr(value, 'tolist') else value)
            if no_arrays:
                lines.append(f"{pad}{field}: '<array of length {len(items)}>'")
            elif items and hasattr(items[0], 'get_fields_and_field_types'):
                lines.append(f'{pad}{field}:')
                for item in items:  # '- ' takes the place of the item's first indent
                    body = message_to_yaml(item, indent + 1, no_arrays)
                    lines.append(f'{pad}- {body[len(pad) + 2:]}' if body else f'{pad}- {{}}')
            else:
                lines.append(f'{pad}{field}: [{", ".join(_yaml_scalar(v) for v in items)}]')
        else:
            name = constant_name(type(message), field, value)
            lines.append(f'{pad}{field}: {_yaml_scalar(value)}' + (f'  # {name}' if name else ''))
    return '\n'.join(lines)


def constant_name(message_class: type, field: str, value: object) -> str | None:
    """The constant of ``message_class`` that names ``value`` of an integer ``field``: one of
    the constants grouped under the field's name (FlightMode's ``mode`` 0: MODE_NOMINAL,
    ``reason``: REASON_*), or under its last word (``failed_motor`` 0: MOTOR_NONE); None when
    no such group has exactly one constant of that value."""
    if isinstance(value, bool) or not isinstance(value, int):
        return None
    metaclass = type(message_class)
    constants = getattr(metaclass, f'_{metaclass.__name__}__constants', None) or {}
    for prefix in (field.upper() + '_', field.rsplit('_', 1)[-1].upper() + '_'):
        names = [n for n, v in constants.items() if n.startswith(prefix) and v == value]
        if len(names) == 1:
            return names[0]
    return None


def _yaml_scalar(value: object) -> str:
    """A scalar as YAML reads it back: strings quoted where YAML needs it, floats as YAML's
    .nan / .inf, booleans as true / false."""
    if isinstance(value, str):
        return _yaml_string(value)
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float) and not math.isfinite(value):
        return '.nan' if math.isnan(value) else ('.inf' if value > 0 else '-.inf')
    if isinstance(value, bytes):
        return str(value[0]) if len(value) == 1 else str(list(value))
    return str(value)


def _yaml_string(text: str) -> str:
    """A string as ros2cli's YAML prints it: bare (odom), quoted only where YAML needs it."""
    import yaml
    dumped = yaml.safe_dump(text, width=1 << 20).rstrip('\n')
    return dumped[:-4] if dumped.endswith('\n...') else dumped


def cmd_topic_echo(topic: str, once: bool, no_arrays: bool) -> int:
    """``ros2 topic echo TOPIC [--once] [--no-arr]``."""
    import rclpy

    def work(node: Node) -> int:
        try:
            message_class, qos = _resolve(node, topic)
        except (LookupError, ImportError, AttributeError) as error:
            return _fail(str(error))
        received = []

        def on_message(message: RosMessage) -> None:
            print(message_to_yaml(message, no_arrays=no_arrays))
            print('---', flush=True)
            received.append(1)

        node.create_subscription(message_class, topic, on_message, qos)
        while rclpy.ok() and not (once and received):
            rclpy.spin_once(node, timeout_sec=0.1)
        return 0
    return _with_node(work)


def interface_class(type_name: str, kind: str) -> type:
    """The class of ``pkg/<kind>/Type`` (or ``pkg/Type``); ``kind`` is 'msg' or 'srv'.

    LookupError naming the type when it is not installed or not of that kind.
    """
    import importlib
    parts = type_name.strip('/').split('/')
    if len(parts) == 2:
        parts.insert(1, kind)
    if len(parts) != 3 or parts[1] != kind or not all(parts):
        raise LookupError(f"'{type_name}' is not a {kind} type: write it pkg/{kind}/Type")
    package, _, name = parts
    try:
        return getattr(importlib.import_module(f'{package}.{kind}'), name)
    except (ImportError, AttributeError):
        raise LookupError(f"{kind} type '{type_name}' not found (is its package built and "
                          'ros_ws/env.sh sourced?)') from None


def _field_class(element: str) -> type | None:
    """The message class of a field's element type such as 'std_msgs/Header'; None for a
    primitive."""
    return interface_class(element, 'msg') if '/' in element else None


def fill_message(message: RosMessage, values: object, path: str = '') -> RosMessage:
    """Set the fields of ``message`` from ``values`` (a mapping, as yaml.safe_load gives it),
    nested mappings for nested messages, lists for arrays. ValueError naming the field for a
    field the type does not have or a value the field cannot take."""
    if values is None:
        return message
    name = type(message).__name__
    if not isinstance(values, dict):
        raise ValueError(f'{path or name}: expected a mapping of fields, got {values!r}')
    fields = message.get_fields_and_field_types()
    for key, value in values.items():
        where = f'{path}.{key}' if path else str(key)
        if key not in fields:
            raise ValueError(f"{where}: {name} has no field '{key}' (fields: "
                             f"{', '.join(fields)})")
        element, length, bounded = _array_shape(fields[key])
        field_class = _field_class(element)
        if length is not None or bounded:
            if not isinstance(value, list):
                raise ValueError(f'{where}: expected a list for {fields[key]}, got {value!r}')
            if length is not None and (len(value) > length if bounded else len(value) != length):
                raise ValueError(f'{where}: {fields[key]} takes {"at most " if bounded else ""}'
                                 f'{length} items, got {len(value)}')
            items = [fill_message(field_class(), item, f'{where}[{i}]') if field_class
                     else _primitive(element, item, f'{where}[{i}]')
                     for i, item in enumerate(value)]
            value = items
        elif field_class is not None:
            value = fill_message(getattr(message, key), value, where)
        else:
            value = _primitive(element, value, where)
        try:
            setattr(message, key, value)
        except (AssertionError, TypeError, ValueError) as error:
            raise ValueError(f'{where}: cannot set {fields[key]} to {value!r}: {error}') from None
    return message


def _array_shape(type_text: str) -> tuple[str, int | None, bool]:
    """(element type, length or bound, bounded?) of 'double[4]', 'sequence<double>',
    'sequence<double, 8>', 'double[<=8]'; (type, None, False) for a single value."""
    if type_text.startswith('sequence<'):
        inner, _, bound = type_text[len('sequence<'):-1].partition(',')
        return inner.strip(), int(bound) if bound.strip() else None, True
    if type_text.endswith(']') and '[' in type_text:
        element, _, size = type_text[:-1].partition('[')
        if size.startswith('<='):
            return element, int(size[2:]), True
        return element, int(size), False
    return type_text, None, False


_INTEGER_BITS = {'int8': (8, True), 'uint8': (8, False), 'int16': (16, True),
                 'uint16': (16, False), 'int32': (32, True), 'uint32': (32, False),
                 'int64': (64, True), 'uint64': (64, False), 'byte': (8, False),
                 'octet': (8, False), 'char': (8, False)}


def _primitive(type_text: str, value: object, where: str) -> object:
    """``value`` checked (and converted) for a primitive field of type ``type_text``: the
    generated Python messages do not check (unless ROS_PYTHON_CHECK_FIELDS is set)."""
    base = type_text.split('<=')[0]
    if base in _INTEGER_BITS:
        bits, signed = _INTEGER_BITS[base]
        low, high = (-(1 << (bits - 1)), (1 << (bits - 1)) - 1) if signed else (0, (1 << bits) - 1)
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            raise ValueError(f'{where}: {base} takes an integer in [{low}, {high}], '
                             f'got {value!r}')
        return bytes([value]) if base in ('byte', 'octet') else value
    if base in ('float', 'double'):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f'{where}: {base} takes a number, got {value!r}')
        return float(value)
    if base == 'boolean':
        if not isinstance(value, bool):
            raise ValueError(f'{where}: boolean takes true or false, got {value!r}')
        return value
    if base in ('string', 'wstring'):
        if not isinstance(value, str):
            value = '' if value is None else str(value)  # YAML reads 'abc: 1' as a number
        bound = type_text.partition('<=')[2]
        if bound and len(value) > int(bound):
            raise ValueError(f'{where}: {type_text} takes at most {bound} characters')
        return value
    return value


def parse_values(text: str, message_class: type[_Message]) -> _Message:
    """A message of ``message_class`` from ros2cli's YAML ``values`` argument."""
    import yaml
    try:
        values = yaml.safe_load(text) if text.strip() else None
    except yaml.YAMLError as error:
        mark = getattr(error, 'problem_mark', None)
        where = f' at line {mark.line + 1}, column {mark.column + 1}' if mark else ''
        raise ValueError(f'values are not YAML ({getattr(error, "problem", None) or error}'
                         f'{where}): {text!r}') from None
    return fill_message(message_class(), values)


def cmd_topic_pub(topic: str, type_name: str, values: str, rate_hz: float, times: int | None,
                  wait_subscribers: int | None, durability: str | None) -> int:
    """Publish ``values`` on ``topic`` at ``rate_hz``, ``times`` times (None: until Ctrl-C),
    as ros2cli's `topic pub` does: with a count, first wait for ``wait_subscribers``
    matching subscriptions (10 s at most), then for every reliable subscriber's
    acknowledgment before leaving."""
    import rclpy
    from rclpy.duration import Duration
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    try:
        message_class = interface_class(type_name, 'msg')
        message = parse_values(values, message_class)
    except (LookupError, ValueError) as error:
        return _fail(str(error))
    if rate_hz <= 0.0 or not math.isfinite(rate_hz):
        return _fail(f'-r/--rate must be a positive number of Hz, got {rate_hz:g}')

    def work(node: Node) -> int:
        if durability is None:
            # Offer what every subscriber there asks for: a transient-local reader (a latched
            # topic's) matches only a transient-local writer; reliable matches every reader.
            _wait_for_graph(node, 0.5)
            latched = any(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                          for i in node.get_subscriptions_info_by_topic(topic))
        else:
            latched = durability == 'transient_local'
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                         else DurabilityPolicy.VOLATILE)
        publisher = node.create_publisher(message_class, topic, qos)
        wanted = wait_subscribers if wait_subscribers is not None else (1 if times else 0)
        deadline = time.monotonic() + 10.0
        while publisher.get_subscription_count() < wanted:
            if time.monotonic() > deadline:
                print(f'ros2: warning: {publisher.get_subscription_count()} of {wanted} '
                      f'subscriptions matched on {topic} after 10 s; publishing anyway',
                      file=sys.stderr)
                break
            rclpy.spin_once(node, timeout_sec=0.05)
        print('publisher: beginning loop', flush=True)
        count = 0
        next_at = time.monotonic()
        while rclpy.ok() and (times is None or count < times):
            publisher.publish(message)
            count += 1
            print(f'publishing #{count}: {message!r}\n', flush=True)
            if times is not None and count >= times:
                break
            next_at += 1.0 / rate_hz
            while time.monotonic() < next_at:
                rclpy.spin_once(node, timeout_sec=max(0.0, next_at - time.monotonic()))
        publisher.wait_for_all_acked(Duration(seconds=5))
        return 0
    return _with_node(work)


def cmd_service_call(service: str, type_name: str, values: str, rate_hz: float | None,
                     timeout_s: float = 10.0) -> int:
    """Call ``service`` with ``values`` once (or at ``rate_hz`` until Ctrl-C) and print the
    request and the response as ros2cli's `service call` does."""
    import rclpy

    from birotor_node_kit.node_support import call_service
    try:
        service_class = interface_class(type_name, 'srv')
        request = parse_values(values, service_class.Request)
    except (LookupError, ValueError) as error:
        return _fail(str(error))
    if rate_hz is not None and (rate_hz <= 0.0 or not math.isfinite(rate_hz)):
        return _fail(f'-r/--rate must be a positive number of Hz, got {rate_hz:g}')

    def work(node: Node) -> int:
        client = node.create_client(service_class, service)
        print('waiting for service to become available...', flush=True)
        while True:
            started = time.monotonic()
            print(f'requester: making request: {request!r}\n', flush=True)
            try:
                response = call_service(client, request,
                                        lambda: rclpy.spin_once(node, timeout_sec=0.05),
                                        timeout_s)
            except TimeoutError:
                return _fail(f'no service {service} after {timeout_s:.0f} s'
                             if not client.service_is_ready() else
                             f'no answer from {service} after {timeout_s:.0f} s')
            print(f'response:\n{response!r}\n', flush=True)
            if rate_hz is None:
                return 0
            while time.monotonic() < started + 1.0 / rate_hz:
                rclpy.spin_once(node, timeout_sec=0.05)
    return _with_node(work)


def cmd_topic_hz(topic: str, window: int) -> int:
    """``ros2 topic hz TOPIC [--window N]``."""
    import rclpy

    def work(node: Node) -> int:
        try:
            message_class, qos = _resolve(node, topic)
        except (LookupError, ImportError, AttributeError) as error:
            return _fail(str(error))
        stamps: list[float] = []
        node.create_subscription(message_class, topic,
                                 lambda _m: stamps.append(time.monotonic()), qos)
        last_print = time.monotonic()
        while rclpy.ok():
            rclpy.spin_once(node, timeout_sec=0.1)
            del stamps[:-window]
            if time.monotonic() - last_print >= 1.0 and len(stamps) > 1:
                periods = [b - a for a, b in zip(stamps[:-1], stamps[1:], strict=True)]
                mean = sum(periods) / len(periods)
                std = math.sqrt(sum((p - mean) ** 2 for p in periods) / len(periods))
                print(f'average rate: {1.0 / mean:.3f}\n\tmin: {min(periods):.4f}s '
                      f'max: {max(periods):.4f}s std dev: {std:.5f}s window: {len(stamps)}',
                      flush=True)
                last_print = time.monotonic()
        return 0
    return _with_node(work)


def _call_parameter_service(node: Node, node_name: str, service: str, service_type: type,
                            request: RosMessage, timeout_s: float = 10.0) -> RosMessage:
    """Call <node>/<service> (rcl_interfaces); the response, or LookupError."""
    import rclpy

    from birotor_node_kit.node_support import call_service
    name = f"/{node_name.lstrip('/')}/{service}"
    client = node.create_client(service_type, name)
    try:
        return call_service(client, request, lambda: rclpy.spin_once(node, timeout_sec=0.1),
                            timeout_s)
    except TimeoutError:
        if not client.service_is_ready():
            raise LookupError(f"no node '{node_name}' (service {name}) after "
                              f'{timeout_s:.0f} s') from None
        raise LookupError(f'no answer from {name} after {timeout_s:.0f} s') from None


def cmd_param_get(node_name: str, name: str) -> int:
    """Print a parameter's value in ros2cli's words ('Boolean value is: True')."""
    from rcl_interfaces.msg import ParameterType
    from rcl_interfaces.srv import GetParameters
    from rclpy.parameter import parameter_value_to_python
    words = {ParameterType.PARAMETER_BOOL: 'Boolean', ParameterType.PARAMETER_INTEGER: 'Integer',
             ParameterType.PARAMETER_DOUBLE: 'Double', ParameterType.PARAMETER_STRING: 'String',
             ParameterType.PARAMETER_BOOL_ARRAY: 'Boolean values are',
             ParameterType.PARAMETER_INTEGER_ARRAY: 'Integer values are',
             ParameterType.PARAMETER_DOUBLE_ARRAY: 'Double values are',
             ParameterType.PARAMETER_STRING_ARRAY: 'String values are',
             ParameterType.PARAMETER_BYTE_ARRAY: 'Byte values are'}

    def work(node: Node) -> int:
        try:
            response = _call_parameter_service(node, node_name, 'get_parameters', GetParameters,
                                               GetParameters.Request(names=[name]))
        except LookupError as error:
            return _fail(str(error))
        value = response.values[0] if response.values else None
        if value is None or value.type == ParameterType.PARAMETER_NOT_SET:
            return _fail(f"parameter '{name}' is not set on '{node_name}'")
        word = words.get(value.type, 'Value')
        verb = '' if word.endswith(' are') else ' value is'
        print(f'{word}{verb}: {parameter_value_to_python(value)}')
        return 0
    return _with_node(work)


def cmd_param_set(node_name: str, name: str, value_text: str) -> int:
    """Set a parameter; exit code 1 with the node's reason when it refuses."""
    from rcl_interfaces.srv import SetParameters
    import yaml

    from birotor_node_kit.node_support import set_parameters_refusal, set_parameters_request
    value = yaml.safe_load(value_text)
    if value is None:
        value = value_text

    def work(node: Node) -> int:
        try:
            request = set_parameters_request({name: value})
        except (TypeError, ValueError) as error:
            return _fail(f'cannot set {name} to {value_text!r}: {error}')
        try:
            response = _call_parameter_service(node, node_name, 'set_parameters', SetParameters,
                                               request)
        except LookupError as error:
            return _fail(str(error))
        refusal = set_parameters_refusal(response)
        if refusal is not None:
            print(f'Setting parameter failed: {refusal}')
            return 1
        print('Set parameter successful')
        return 0
    return _with_node(work)


def build_parser() -> argparse.ArgumentParser:
    """The command line of the minimal ros2."""
    parser = argparse.ArgumentParser(
        prog='ros2',
        description=f'Minimal ros2 (birotor, no ros2cli here). Supports: {SUPPORTED}.')
    sub = parser.add_subparsers(dest='command')
    run = sub.add_parser('run', help='run an executable of a package')
    run.add_argument('package')
    run.add_argument('executable')
    run.add_argument('args', nargs=argparse.REMAINDER)
    pkg = sub.add_parser('pkg', help='package queries (prefix)')
    pkg.add_argument('verb', choices=['prefix'])
    pkg.add_argument('package')
    topic = sub.add_parser('topic', help='topic list / echo / hz / pub')
    topic_sub = topic.add_subparsers(dest='verb')
    listing = topic_sub.add_parser('list')
    listing.add_argument('-t', '--show-types', action='store_true')
    echo = topic_sub.add_parser('echo')
    echo.add_argument('topic')
    echo.add_argument('--once', action='store_true')
    echo.add_argument('--no-arr', action='store_true')
    hz = topic_sub.add_parser('hz')
    hz.add_argument('topic')
    hz.add_argument('--window', type=int, default=100)
    pub = topic_sub.add_parser('pub', help='publish a message (values as YAML)')
    pub.add_argument('topic_name')
    pub.add_argument('message_type', help='pkg/msg/Type')
    pub.add_argument('values', nargs='?', default='{}', help="YAML, e.g. '{data: 2}'")
    pub.add_argument('-r', '--rate', type=float, default=1.0, help='Hz (default 1)')
    once = pub.add_mutually_exclusive_group()
    once.add_argument('-1', '--once', action='store_true', help='publish one message, exit')
    once.add_argument('-t', '--times', type=int, default=None,
                      help='publish this many messages, exit')
    pub.add_argument('-w', '--wait-matching-subscriptions', type=int, default=None,
                     help='subscriptions to wait for first (default 1 with --once / -t)')
    pub.add_argument('--qos-durability', choices=('volatile', 'transient_local'), default=None,
                     help='default: transient_local if a subscriber there asks for it')
    service = sub.add_parser('service', help='service call')
    service_sub = service.add_subparsers(dest='verb')
    call = service_sub.add_parser('call', help='call a service (request as YAML)')
    call.add_argument('service_name')
    call.add_argument('service_type', help='pkg/srv/Type')
    call.add_argument('values', nargs='?', default='{}', help="YAML, e.g. '{motor: 2}'")
    call.add_argument('-r', '--rate', type=float, default=None,
                      help='repeat the call at this rate (Hz) until Ctrl-C')
    param = sub.add_parser('param', help='parameter get / set')
    param_sub = param.add_subparsers(dest='verb')
    get = param_sub.add_parser('get')
    get.add_argument('node')
    get.add_argument('name')
    put = param_sub.add_parser('set')
    put.add_argument('node')
    put.add_argument('name')
    put.add_argument('value')
    return parser


def main(argv: list[str] | None = None) -> int:
    """The minimal ``ros2`` command; the exit code."""
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] in NOT_AVAILABLE:
        return _fail(f"'ros2 {argv[0]}' is not available in this environment: ros2cli is not on "
                     f'PyPI and this minimal ros2 supports only: {SUPPORTED}. '
                     'For bags use `ros2 run birotor_tools record|play`; for scenarios '
                     '`ros2 run birotor_tools scenario`.', 2)
    args = build_parser().parse_args(argv)
    try:
        return _dispatch(args)
    except BrokenPipeError:
        # The reader went away (`| head`): as a shell tool does, stop quietly; the output
        # still buffered goes to /dev/null so that Python's exit flush does not fail again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


def _dispatch(args: argparse.Namespace) -> int:
    if args.command == 'run':
        return cmd_run(args.package, args.executable, args.args)
    if args.command == 'pkg':
        try:
            print(_package_prefix(args.package))
        except LookupError as error:
            return _fail(str(error))
        return 0
    if args.command == 'topic' and args.verb == 'list':
        return cmd_topic_list(args.show_types)
    if args.command == 'topic' and args.verb == 'echo':
        return cmd_topic_echo(args.topic, args.once, args.no_arr)
    if args.command == 'topic' and args.verb == 'hz':
        return cmd_topic_hz(args.topic, args.window)
    if args.command == 'topic' and args.verb == 'pub':
        times = 1 if args.once else args.times
        return cmd_topic_pub(args.topic_name, args.message_type, args.values, args.rate, times,
                             args.wait_matching_subscriptions, args.qos_durability)
    if args.command == 'service' and args.verb == 'call':
        return cmd_service_call(args.service_name, args.service_type, args.values, args.rate)
    if args.command == 'param' and args.verb == 'get':
        return cmd_param_get(args.node, args.name)
    if args.command == 'param' and args.verb == 'set':
        return cmd_param_set(args.node, args.name, args.value)
    build_parser().print_help()
    return 2


if __name__ == '__main__':
    sys.exit(main())
