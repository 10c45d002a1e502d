"""``player`` node: replays a rosbag2 MCAP bag, like ``ros2 bag play``.

    ros2 run birotor_tools play BAG [--ros-args -p rate:=1.0 -p topics:="['/odometry']"
        -p publish_clock:=true -p loop:=false]

BAG is a bag directory (metadata.yaml + .mcap) or a .mcap file (also ``-p bag:=BAG``).
The stored CDR bytes are published unchanged on their topics, with the original timing
(log times) scaled by ``rate``, with each topic's recorded QoS the way rosbag2's player adapts
it (the first recorded publisher's reliability/durability/deadline/lifespan/liveliness,
history KEEP_LAST; depth 10 for transient local topics as rosbag2, ``qos_depth`` otherwise).
So odometry / flight_mode / trajectory topics can be replayed into a running controller.

Other parameters: ``publish_clock`` (publish rosgraph_msgs/Clock on /clock from the log
times, reliable depth 10 like the simulator's /clock, which best-effort readers accept too;
/clock from the bag is then not replayed),
``clock_rate`` (Hz of /clock while waiting between messages, default 100), ``loop``,
``delay`` (s before starting), ``wait_for_subscribers`` (string[]: start once these topics
have a matched subscription, or after ``wait_timeout`` s), ``qos_depth`` (default 100).
Exit code 0 (also on Ctrl-C / SIGTERM), 1 if the bag cannot be read (message names the file).
"""

from __future__ import annotations

from collections.abc import Sequence
import sys
import threading
import time
from typing import TYPE_CHECKING

from birotor_tools.bag_reader import BagError, BagReader, cli_warnings
from birotor_tools.record_node import import_message_class, init_with_stop_signals

if TYPE_CHECKING:  # imported where used: importing this module needs no rclpy
    from rclpy.node import Node
    from rclpy.qos import QoSProfile

NODE_NAME = 'player'
CLOCK_TOPIC = '/clock'

_RELIABILITY = {'reliable': 1, 'best_effort': 2, 'best_available': 4}
_DURABILITY = {'transient_local': 1, 'volatile': 2, 'best_available': 4}
_LIVELINESS = {'automatic': 1, 'manual_by_topic': 3, 'best_available': 5}


def playback_qos(profiles: list[dict], default_depth: int = 100) -> QoSProfile:
    """rclpy QoSProfile to offer for a topic recorded with ``profiles`` (rosbag2 YAML dicts).

    As rosbag2's ``Rosbag2QoS::adapt_offer_to_recorded_offers``: the first profile if all
    agree on the compatibility policies, else the default (reliable, volatile).
    """
    from rclpy.duration import Duration
    from rclpy.qos import (
        DurabilityPolicy,
        HistoryPolicy,
        LivelinessPolicy,
        QoSProfile,
        ReliabilityPolicy,
    )

    from birotor_tools import bag_format

    def same(a: dict, b: dict) -> bool:
        keys = ('reliability', 'durability', 'deadline', 'liveliness',
                'liveliness_lease_duration')
        return all(a.get(k) == b.get(k) for k in keys)

    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=default_depth,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
    if not profiles or not all(same(profiles[0], p) for p in profiles[1:]):
        return qos
    p = profiles[0]
    rel = _RELIABILITY.get(str(p.get('reliability')), 1)
    dur = _DURABILITY.get(str(p.get('durability')), 2)
    qos.reliability = ReliabilityPolicy(rel)
    qos.durability = DurabilityPolicy(dur)
    if qos.durability == DurabilityPolicy.TRANSIENT_LOCAL:
        qos.depth = 10
    live = _LIVELINESS.get(str(p.get('liveliness')))
    if live is not None:
        qos.liveliness = LivelinessPolicy(live)
    for name in ('deadline', 'lifespan', 'liveliness_lease_duration'):
        if isinstance(p.get(name), dict):
            ns = bag_format.duration_ns(p[name])
            if ns < bag_format.DURATION_INFINITE_NS:
                setattr(qos, name, Duration(nanoseconds=ns))
    return qos


def _make_player_class() -> type[Node]:
    from rcl_interfaces.msg import ParameterDescriptor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    class Player(Node):
        """Publishes a bag's messages from a background thread (:meth:`start`)."""

        def __init__(self, bag: str | None = None, **kwargs):
            super().__init__(NODE_NAME, **kwargs)
            dynamic = ParameterDescriptor(dynamic_typing=True)
            self.declare_parameter('bag', bag or '')
            self.declare_parameter('rate', 1.0)
            self.declare_parameter('topics', None, dynamic)
            self.declare_parameter('publish_clock', False)
            self.declare_parameter('clock_rate', 100.0)
            self.declare_parameter('loop', False)
            self.declare_parameter('delay', 0.0)
            self.declare_parameter('wait_for_subscribers', None, dynamic)
            self.declare_parameter('wait_timeout', 10.0)
            self.declare_parameter('qos_depth', 100)
            self.bag_path = bag or self.get_parameter('bag').value
            if not self.bag_path:
                raise BagError('(no bag)', 'give the bag: play BAG or -p bag:=BAG')
            self.rate = float(self.get_parameter('rate').value)
            if not self.rate > 0.0:
                raise ValueError(f'rate must be > 0, not {self.rate}')
            self.publish_clock = bool(self.get_parameter('publish_clock').value)
            self.clock_period = 1.0 / max(1.0, float(self.get_parameter('clock_rate').value))
            self.loop = bool(self.get_parameter('loop').value)
            self.delay = max(0.0, float(self.get_parameter('delay').value))
            self.wait_timeout = float(self.get_parameter('wait_timeout').value)
            self.wait_topics = _names(self.get_parameter('wait_for_subscribers').value)
            depth = max(1, int(self.get_parameter('qos_depth').value))

            self.reader = BagReader(self.bag_path)
            topics = self.reader.topics()  # raises BagError for unreadable files
            wanted = _names(self.get_parameter('topics').value)
            self.publishers_by_topic = {}
            for name, info in sorted(topics.items()):
                if wanted and name not in wanted:
                    continue
                if self.publish_clock and name == CLOCK_TOPIC:
                    continue
                cls = import_message_class(info.type)
                if cls is None:
                    self.get_logger().warning(
                        f'{name}: type {info.type} is not installed here; not replayed')
                    continue
                qos = playback_qos(info.offered_qos_profiles, depth)
                self.publishers_by_topic[name] = self.create_publisher(cls, name, qos)
            self.clock_pub = None
            if self.publish_clock:
                # reliable (the project's /clock QoS, docs/conventions.md): a reliable
                # publisher serves best-effort readers (rclpy's TimeSource) and reliable ones
                self.clock_pub = self.create_publisher(
                    Clock, CLOCK_TOPIC,
                    QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
            self._clock_msg = Clock()
            self._last_clock = -1
            self.stop_event = threading.Event()
            self.done = threading.Event()
            self.published = 0
            self.error: Exception | None = None
            self._thread: threading.Thread | None = None
            self.get_logger().info(
                f'playing {self.bag_path}: {len(self.publishers_by_topic)} topics, '
                f'rate {self.rate}' + (', publishing /clock' if self.publish_clock else ''))

        # ------------------------------------------------------------------ playback
        def start(self) -> None:
            self._thread = threading.Thread(target=self._run, name='player', daemon=True)
            self._thread.start()

        def stop(self) -> None:
            self.stop_event.set()
            if self._thread is not None:
                self._thread.join(timeout=5.0)

        def _publish_clock(self, stamp_ns: int) -> None:
            """Publish /clock at ``stamp_ns`` unless that would not advance it."""
            if self.clock_pub is None or stamp_ns <= self._last_clock:
                return
            self._last_clock = stamp_ns
            self._clock_msg.clock.sec = stamp_ns // 1_000_000_000
            self._clock_msg.clock.nanosec = stamp_ns % 1_000_000_000
            self.clock_pub.publish(self._clock_msg)

        def _wait_for_subscribers(self) -> None:
            if not self.wait_topics:
                return
            deadline = time.monotonic() + self.wait_timeout
            pending = [t for t in self.wait_topics if t in self.publishers_by_topic]
            while pending and time.monotonic() < deadline and not self.stop_event.is_set():
                pending = [t for t in pending
                           if self.publishers_by_topic[t].get_subscription_count() == 0]
                if pending:
                    self.stop_event.wait(0.01)
            if pending:
                self.get_logger().warning(f'no subscriber on {pending} after '
                                          f'{self.wait_timeout} s; playing anyway')

        def _sleep_until(self, wall_target: float, log_time: int, bag_start: int,
                         wall_start: float) -> bool:
            """Wait for ``wall_target`` (monotonic), publishing /clock meanwhile (never past
            ``log_time``, the time of the message waited for)."""
            while not self.stop_event.is_set():
                remaining = wall_target - time.monotonic()
                if remaining <= 0:
                    return True
                if self.clock_pub is not None:
                    step = min(remaining, self.clock_period)
                    if self.stop_event.wait(step):
                        return False
                    elapsed = (time.monotonic() - wall_start) * self.rate
                    self._publish_clock(min(log_time, bag_start + int(elapsed * 1e9)))
                else:
                    if self.stop_event.wait(min(remaining, 0.1)):
                        return False
            return False

        def _run(self) -> None:
            try:
                self._wait_for_subscribers()
                if self.delay and self.stop_event.wait(self.delay):
                    return
                topics = list(self.publishers_by_topic)
                while not self.stop_event.is_set():
                    self._play_once(topics)
                    if not self.loop:
                        break
            except Exception as exc:
                self.error = exc
            finally:
                self.done.set()

        def _play_once(self, topics: list[str]) -> None:
            bag_start = None
            wall_start = 0.0
            self._last_clock = -1
            for msg in self.reader.iter_raw(topics):
                if self.stop_event.is_set():
                    return
                if bag_start is None:
                    bag_start = msg.log_time
                    wall_start = time.monotonic()
                target = wall_start + (msg.log_time - bag_start) / 1e9 / self.rate
                if not self._sleep_until(target, msg.log_time, bag_start, wall_start):
                    return
                self._publish_clock(msg.log_time)
                self.publishers_by_topic[msg.topic].publish(msg.data)
                self.published += 1

    return Player


_PLAYER_CLASS = None


def player_class() -> type:
    """The Player node class (rclpy imported only when a player is made)."""
    global _PLAYER_CLASS
    if _PLAYER_CLASS is None:
        _PLAYER_CLASS = _make_player_class()
    return _PLAYER_CLASS


def _names(value: str | Sequence[str] | None) -> list[str]:
    if not value:
        return []
    if isinstance(value, str):
        value = [value]
    return [n if n.startswith('/') else '/' + n for n in value if n]


def main(args: list[str] | None = None) -> int:
    """``ros2 run birotor_tools play``: play a bag until its end or Ctrl-C; the exit code."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.utilities import remove_ros_args

    from birotor_node_kit.executor import make_executor

    argv = sys.argv if args is None else args
    plain = remove_ros_args(args=argv)[1:]
    if any(a in ('-h', '--help') for a in plain):
        print(__doc__)
        return 0
    bag = plain[0] if plain else None
    cli_warnings('play')
    stop = init_with_stop_signals(argv)
    node = None
    code = 0
    try:
        node = player_class()(bag=bag)
        executor = make_executor()
        executor.add_node(node)
        node.start()
        while not stop.is_set() and not node.done.is_set():
            executor.spin_once(timeout_sec=0.05)
        node.stop()
        if node.error is not None:
            raise node.error
        print(f'play: published {node.published} messages', flush=True)
    except BagError as exc:
        print(f'play: error: {exc}', file=sys.stderr)
        code = 1
    except ValueError as exc:
        print(f'play: error: {exc}', file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.stop()
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
