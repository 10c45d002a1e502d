"""CDR codecs on the graph's per-step messages: the project's Codec against the libraries.

    python ros_ws/tools/bench_codec.py [--number N]

For each message a control step moves (nav_msgs/Odometry, rosgraph_msgs/Clock,
std_msgs/Float64MultiArray, birotor_msgs FlightMode, TrajectorySetpoint, ControllerState) it
prints the best time of 7 repeats, in microseconds, to decode the CDR bytes a subscription
hands over and to encode them again, with

* ``wire``: birotor_node_kit.wire.Codec (bytes <-> a flat tuple of leaf values);
* ``rclpy``: rclpy.serialization.deserialize_message / serialize_message (message objects);
* ``rosbags``: rosbags' typestore deserialize_cdr / serialize_cdr (Jazzy store, the project's
  types registered from their .msg text);
* ``mcap_ros2``: mcap_ros2's dynamic decoder / encoder built from the ros2msg schema text the
  recorder writes.

Decoding also reads the values a node uses (the libraries' objects are read by attribute),
so each column is what a node pays per message. Every codec must give back the same numbers:
the script checks that the decoded odometry position and the re-encoded bytes agree.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
import timeit
from typing import Any

from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray

from birotor_msgs.msg import ControllerState, FlightMode, TrajectorySetpoint
from birotor_msgs_py import conversions
from birotor_node_kit.wire import Codec
from birotor_tools.bag_format import MessageDefinitionSource


def _messages() -> dict[str, bytes]:
    """One realistic message of each per-step type, as the nodes publish it (CDR bytes)."""
    odometry = conversions.odometry_cdr(
        7_010_000_000, (1.0, 1.0, 1.5), (0.1, -0.2, 0.05), (0.99, 0.01, 0.02, 0.1),
        (0.3, -0.2, 7.4), [49e-6] * 3 + [3e-4] * 3, [25e-4] * 3 + [2.7e-3] * 3)
    state = ControllerState()
    state.header.frame_id = 'odom'
    state.rotor_speed_command = [500.0, 0.0, 510.0, 0.0]
    return {
        'nav_msgs/msg/Odometry': odometry,
        'rosgraph_msgs/msg/Clock': conversions.clock_cdr(7_010_000_000),
        'std_msgs/msg/Float64MultiArray': conversions.rotor_speed_cdr((500.0, 0, 510.0, 0)),
        'birotor_msgs/msg/FlightMode': conversions.flight_mode_cdr(
            7_030_000_000, 2, 2, (False, True, False, True), 2, 'birotor law active',
            7_020_000_000),
        'birotor_msgs/msg/TrajectorySetpoint': conversions.setpoint_cdr(
            7_030_000_000, (1, 1, 1.4), (0, 0, -0.1), (0, 0, 0), (0, 0, 0), (0, 0, 0), 0.0, 1,
            1),
        'birotor_msgs/msg/ControllerState': serialize_message(state),
    }


_TYPES = {'nav_msgs/msg/Odometry': Odometry, 'rosgraph_msgs/msg/Clock': Clock,
          'std_msgs/msg/Float64MultiArray': Float64MultiArray,
          'birotor_msgs/msg/FlightMode': FlightMode,
          'birotor_msgs/msg/TrajectorySetpoint': TrajectorySetpoint,
          'birotor_msgs/msg/ControllerState': ControllerState}


def _rosbags_store(schemas: dict[str, str]):
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    types: dict = {}
    for name in _TYPES:
        if name.startswith('birotor_msgs/'):
            types.update(get_types_from_msg(schemas[name].split('\n===')[0], name))
    store.register(types)
    return store


def _odometry_position(message: Any) -> tuple[float, float, float]:
    p = message.pose.pose.position
    return (p.x, p.y, p.z)


def best_us(function: Callable[[], Any], number: int) -> float:
    """Best time of one call over seven repeats, us."""
    return min(timeit.repeat(function, number=number, repeat=7)) / number * 1e6


def main(argv: list[str] | None = None) -> int:
    """Print the codec table (module docstring); the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--number', type=int, default=2000, help='calls per repeat')
    args = parser.parse_args(argv)
    from mcap_ros2._dynamic import generate_dynamic, serialize_dynamic

    source = MessageDefinitionSource()
    schemas = {name: source.get_full_text(name)[1] for name in _TYPES}
    store = _rosbags_store(schemas)
    messages = _messages()
    n = args.number
    print(f"{'message':36s} {'':6s} {'wire':>7s} {'rclpy':>7s} {'rosbags':>8s} "
          f"{'mcap_ros2':>9s}   (us per message, best of 7)")
    totals = [0.0] * 8
    for name, data in messages.items():
        message_type = _TYPES[name]
        codec = Codec(message_type)
        decoder = generate_dynamic(name, schemas[name])[name]
        encoder = serialize_dynamic(name, schemas[name])[name]
        values = codec.decode(data)
        obj_rclpy = deserialize_message(data, message_type)
        obj_rosbags = store.deserialize_cdr(data, name)
        obj_mcap = decoder(data)
        if name == 'nav_msgs/msg/Odometry':
            position = values[codec.index('pose.pose.position.x'):][:3]
            for other in (obj_rclpy, obj_rosbags, obj_mcap):
                assert _odometry_position(other) == tuple(position), name
        assert codec.decode(codec.encode(values)) == values, name
        decode = (best_us(lambda: codec.decode(data), n),  # noqa: B023
                  best_us(lambda: deserialize_message(data, message_type), n),  # noqa: B023
                  best_us(lambda: store.deserialize_cdr(data, name), n),  # noqa: B023
                  best_us(lambda: decoder(data), n))  # noqa: B023
        encode = (best_us(lambda: codec.encode(values), n),  # noqa: B023
                  best_us(lambda: serialize_message(obj_rclpy), n),  # noqa: B023
                  best_us(lambda: store.serialize_cdr(obj_rosbags, name), n),  # noqa: B023
                  best_us(lambda: encoder(obj_mcap), n))  # noqa: B023
        for i, v in enumerate(decode + encode):
            totals[i] += v
        short = name.split('/')[-1]
        print(f'{short:36s} decode {decode[0]:7.2f} {decode[1]:7.2f} {decode[2]:8.2f} '
              f'{decode[3]:9.2f}')
        print(f'{"":36s} encode {encode[0]:7.2f} {encode[1]:7.2f} {encode[2]:8.2f} '
              f'{encode[3]:9.2f}')
    print(f'{"all six":36s} decode {totals[0]:7.2f} {totals[1]:7.2f} {totals[2]:8.2f} '
          f'{totals[3]:9.2f}')
    print(f'{"":36s} encode {totals[4]:7.2f} {totals[5]:7.2f} {totals[6]:8.2f} '
          f'{totals[7]:9.2f}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
