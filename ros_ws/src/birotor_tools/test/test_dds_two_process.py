"""Two processes exchange every birotor_msgs message over real DDS; every field arrives intact.

This file is also the program of both processes (`python test_dds_two_process.py publish` /
`receive`): the publisher sends one message of each type, every field set to a value unlike
its default (fixed arrays, nested headers and times, strings with non-ASCII text, integers at
the ends of their range, doubles that float32 would round), latched, and serves them until
SIGINT; the receiver compares what it gets with the same construction, prints it as JSON and
exits 0 only if all are equal. The test checks both exit codes (the publisher's after its
SIGINT) and the JSON again. Loopback DDS, the run's ROS_DOMAIN_ID.
"""

from __future__ import annotations

import importlib
import json
import math
import sys
import time

import pytest
from rosidl_parser.definition import AbstractSequence, AbstractString, Array, NamespacedType

TYPES = ('ControllerState', 'FlightMode', 'MotorFault', 'Touchdown', 'TrajectorySetpoint')
TIMEOUT_S = 30.0
_INTEGER_RANGES = {
    'uint8': (0, 255), 'octet': (0, 255), 'char': (0, 255), 'int8': (-128, 127),
    'uint16': (0, 65535), 'int16': (-32768, 32767), 'uint32': (0, 2**32 - 1),
    'int32': (-2**31, 2**31 - 1), 'uint64': (0, 2**64 - 1), 'int64': (-2**63, 2**63 - 1),
}


def message_class(name: str) -> type:
    return getattr(importlib.import_module('birotor_msgs.msg'), name)


def topic_of(name: str) -> str:
    return f'two_process/{name}'


def _scalar(type_name: str, index: int):
    """A value of a basic type unlike its default; index makes each field's value its own."""
    if type_name == 'boolean':
        return True
    if type_name in ('double', 'long double'):
        return (-1.0) ** index * math.pi * (index + 1) / 7.0  # not exact in float32
    if type_name == 'float':
        return (index + 1) * 0.25
    low, high = _INTEGER_RANGES[type_name]
    step = index * 7919 % 97  # in range for uint8 (rclpy does not check: 302 goes out as 46)
    return high - step if index % 2 == 0 else low + step + 1


def _value(slot_type, index: int):
    if isinstance(slot_type, NamespacedType):
        module = importlib.import_module('.'.join(slot_type.namespaces))
        return fill(getattr(module, slot_type.name)(), index)
    if isinstance(slot_type, AbstractString):
        return f'field {index}: ünïcødé ✓ "quoted" \t end'
    if isinstance(slot_type, (Array, AbstractSequence)):
        size = slot_type.size if isinstance(slot_type, Array) else 3
        element = slot_type.value_type
        if getattr(element, 'typename', None) == 'boolean':
            return [j % 3 != 1 for j in range(size)]
        return [_value(element, index + 10 * j + 1) for j in range(size)]
    return _scalar(slot_type.typename, index)


def fill(message, start: int = 0):
    """Set every field of message (recursively) to a value unlike its default; return it."""
    for offset, (name, slot_type) in enumerate(zip(message.get_fields_and_field_types(),
                                                   message.SLOT_TYPES, strict=True)):
        setattr(message, name, _value(slot_type, start * 100 + offset))
    return message


def expected(name: str):
    return fill(message_class(name)(), TYPES.index(name) + 1)


def plain(value):
    """A message as JSON-able dicts and lists (floats kept exact by json's repr)."""
    if hasattr(value, 'get_fields_and_field_types'):
        return {name: plain(getattr(value, name)) for name in value.get_fields_and_field_types()}
    if hasattr(value, 'tolist'):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    return value


def leaves(tree, path=''):
    """(path, value) of every leaf field; a fixed array counts as one leaf."""
    if isinstance(tree, dict):
        for key, value in tree.items():
            yield from leaves(value, f'{path}.{key}' if path else key)
    elif isinstance(tree, list) and tree and isinstance(tree[0], dict):
        for i, value in enumerate(tree):
            yield from leaves(value, f'{path}[{i}]')
    else:
        yield path, tree


# ---- the two programs -------------------------------------------------------------------
def _qos():
    from birotor_msgs_py.topics import QOS_LATCHED
    return QOS_LATCHED


def _spin_until(executor, condition, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=0.02)
    return True


def _start(name: str):
    """(context, node, executor) of a program, each its own (torn down in reverse)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node(name, context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    return context, node, executor


def _stop(context, node, executor) -> None:
    import rclpy

    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def publish_main() -> int:
    """Publish one latched message of each type, then serve them until SIGINT (exit 0)."""
    from rclpy.executors import ExternalShutdownException

    context, node, executor = _start('two_process_publisher')
    try:
        publishers = [node.create_publisher(message_class(n), topic_of(n), _qos())
                      for n in TYPES]
        for name, publisher in zip(TYPES, publishers, strict=True):
            publisher.publish(expected(name))
        deadline = time.monotonic() + 2 * TIMEOUT_S
        while context.ok():
            if time.monotonic() > deadline:
                print('publisher: never stopped', file=sys.stderr)
                return 1
            executor.spin_once(timeout_sec=0.05)
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        _stop(context, node, executor)


def receive_main() -> int:
    """Receive one message of each type; print them as JSON; exit 0 if all are intact."""
    context, node, executor = _start('two_process_receiver')
    received = {}
    try:
        for name in TYPES:
            node.create_subscription(message_class(name), topic_of(name),
                                     lambda m, name=name: received.setdefault(name, m), _qos())
        if not _spin_until(executor, lambda: len(received) == len(TYPES), TIMEOUT_S):
            print(f'receiver: missing {sorted(set(TYPES) - set(received))}', file=sys.stderr)
            return 2
        print(json.dumps({name: plain(m) for name, m in received.items()}, ensure_ascii=False))
        broken = [name for name in TYPES if received[name] != expected(name)]
        for name in broken:
            print(f'receiver: {name} differs:\n got {plain(received[name])}\n want '
                  f'{plain(expected(name))}', file=sys.stderr)
        return 1 if broken else 0
    finally:
        _stop(context, node, executor)


# ---- the test ---------------------------------------------------------------------------
def _process(role: str):
    from birotor_testing import NodeProcess

    return NodeProcess('birotor_tools', f'two_process_{role}',
                       command=[sys.executable, __file__, role])


def test_dds_two_process_fill_sets_every_field_unlike_its_default():
    from rclpy.serialization import deserialize_message, serialize_message

    for name in TYPES:
        default = dict(leaves(plain(message_class(name)())))
        for path, value in leaves(plain(expected(name))):
            assert value != default[path], f'{name}.{path} keeps its default {value!r}'
        # In range for its type: the CDR round trip in this process changes nothing.
        message = expected(name)
        assert deserialize_message(serialize_message(message), type(message)) == message, name


@pytest.mark.parametrize('first', ['receive', 'publish'])
def test_dds_two_process_every_message_arrives_intact(first):
    """Receiver first: the live path; publisher first: the receiver joins late (latched)."""
    processes = {role: _process(role) for role in ('receive', 'publish')}
    receiver, publisher = processes['receive'], processes['publish']
    second = processes['publish' if first == 'receive' else 'receive']
    with processes[first], second:
        receive_code = receiver.wait_exit(TIMEOUT_S + 10.0)
        publish_code = publisher.stop(timeout_s=30.0)  # SIGINT: it served, it must exit 0
        receiver.assert_exit(0, receive_code)
        publisher.assert_exit(0, publish_code)
        got = json.loads(receiver.stdout())
    assert sorted(got) == sorted(TYPES)
    for name in TYPES:
        want = plain(expected(name))
        assert got[name] == want, name
        # The JSON round trip is exact for doubles too (repr), so this is bit-for-bit.
        assert got[name]['header']['frame_id'] == want['header']['frame_id']
    state = got['ControllerState']
    assert state['rotor_speed_command'] == plain(expected('ControllerState').rotor_speed_command)
    assert len(state['saturated']) == 4 and state['saturated'] == [True, False, True, True]
    assert got['FlightMode']['detail'].startswith('field ') and '✓' in got['FlightMode']['detail']
    assert got['MotorFault']['onset'] == plain(expected('MotorFault').onset)


if __name__ == '__main__':
    roles = {'publish': publish_main, 'receive': receive_main}
    sys.exit(roles[sys.argv[1]]())
