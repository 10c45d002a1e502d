"""A minimal `ros2` command for environments without ros2cli (the PyPI Jazzy wheels).

ros2cli is not published on PyPI, so the bootstrap installs this as `.venv/bin/ros2` only
where the real one is missing. It supports what running and watching the birotor nodes by
hand needs:

    ros2 run <package> <executable> [args...]     (same lookup as ros2cli: <prefix>/lib/<pkg>)
    ros2 pkg prefix <package>
    ros2 topic list [-t]
    ros2 topic echo <topic> [--once] [--no-arr]
    ros2 topic hz <topic> [--window N]
    ros2 param get <node> <name>
    ros2 param set <node> <name> <value>          (value as YAML, as ros2cli reads it)

Every other subcommand says it is not available here. With a real Jazzy install sourced, the
real ros2cli is used instead and this file is never run.
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
import sys
import time

SUPPORTED = 'run, pkg prefix, topic list, topic echo, topic hz, param get, param set'
NOT_AVAILABLE = (
    'bag', 'launch', 'node', 'service', 'action', 'interface', 'doctor', 'daemon',
    'lifecycle', 'multicast', 'security', 'component', 'wtf',
)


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


def _with_node(work) -> int:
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


def _wait_for_graph(node, seconds: float = 1.5) -> list[tuple[str, list[str]]]:
    import rclpy
    deadline = time.monotonic() + seconds
    topics = node.get_topic_names_and_types()
    while time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
        topics = node.get_topic_names_and_types()
    return topics


def cmd_topic_list(show_types: bool) -> int:
    def work(node) -> int:
        for name, types in sorted(_wait_for_graph(node)):
            print(f"{name} [{', '.join(types)}]" if show_types else name)
        return 0
    return _with_node(work)


def _resolve(node, topic: str, timeout_s: float = 5.0):
    """Wait for a publisher of topic; return (message class, QoS matching the publishers)."""
    import importlib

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
    type_name = infos[0].topic_type
    package, _, name = type_name.split('/')
    message_class = getattr(importlib.import_module(f'{package}.msg'), name)
    reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
    latched = all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
    qos = QoSProfile(
        depth=10,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
    return message_class, qos


def message_to_yaml(message, indent: int = 0, no_arrays: bool = False) -> str:
    """Render a ROS message as YAML-like text, as `ros2 topic echo` does."""
    lines = []
    pad = '  ' * indent
    for field in message.get_fields_and_field_types():
        value = getattr(message, field)
        if hasattr(value, 'get_fields_and_field_types'):
            lines.append(f'{pad}{field}:')
            lines.append(message_to_yaml(value, indent + 1, no_arrays))
        elif isinstance(value, (list, tuple)) or hasattr(value, 'tolist'):
            items = list(value.tolist() if hasattr(value, 'tolist') else value)
            if no_arrays:
                lines.append(f"{pad}{field}: '<array of length {len(items)}>'")
            elif items and hasattr(items[0], 'get_fields_and_field_types'):
                lines.append(f'{pad}{field}:')
                for item in items:
                    body = message_to_yaml(item, indent + 2, no_arrays).lstrip()
                    lines.append(f'{pad}- {body}')
            else:
                lines.append(f'{pad}{field}: {items}')
        else:
            lines.append(f'{pad}{field}: {_yaml_string(value)}' if isinstance(value, str)
                         else f'{pad}{field}: {value}')
    return '\n'.join(lines)


def _yaml_string(text: str) -> str:
    """A string as ros2cli's YAML prints it: bare (odom), quoted only where YAML needs it."""
    import yaml
    dumped = yaml.safe_dump(text, width=1 << 20).rstrip('\n')
    return dumped[:-4] if dumped.endswith('\n...') else dumped


def cmd_topic_echo(topic: str, once: bool, no_arrays: bool) -> int:
    import rclpy

    def work(node) -> int:
        try:
            message_class, qos = _resolve(node, topic)
        except (LookupError, ImportError, AttributeError) as error:
            return _fail(str(error))
        received = []

        def on_message(message) -> None:
            print(message_to_yaml(message, no_arrays=no_arrays))
            print('---', flush=True)
            received.append(1)

        node.create_subscription(message_class, topic, on_message, qos)
        while rclpy.ok() and not (once and received):
            rclpy.spin_once(node, timeout_sec=0.1)
        return 0
    return _with_node(work)


def cmd_topic_hz(topic: str, window: int) -> int:
    import rclpy

    def work(node) -> int:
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


def _call_parameter_service(node, node_name: str, service: str, service_type, request,
                            timeout_s: float = 10.0):
    """Call <node>/<service> (rcl_interfaces); the response, or LookupError."""
    import rclpy

    from birotor_msgs_py.node_support import call_service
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

    def work(node) -> int:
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

    from birotor_msgs_py.node_support import set_parameters_refusal, set_parameters_request
    value = yaml.safe_load(value_text)
    if value is None:
        value = value_text

    def work(node) -> int:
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
    topic = sub.add_parser('topic', help='topic list / echo / hz')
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
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] in NOT_AVAILABLE:
        return _fail(f"'ros2 {argv[0]}' is not available in this environment: ros2cli is not on "
                     f'PyPI and this minimal ros2 supports only: {SUPPORTED}. '
                     'For bags use `ros2 run birotor_tools record|play`; for scenarios '
                     '`ros2 run birotor_tools scenario`.', 2)
    args = build_parser().parse_args(argv)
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
    if args.command == 'param' and args.verb == 'get':
        return cmd_param_get(args.node, args.name)
    if args.command == 'param' and args.verb == 'set':
        return cmd_param_set(args.node, args.name, args.value)
    build_parser().print_help()
    return 2


if __name__ == '__main__':
    sys.exit(main())
