"""``recorder`` node: records topics to a rosbag2 (Jazzy) MCAP bag, like ``ros2 bag record``.

    ros2 run birotor_tools record [--ros-args -p topics:="['/odometry', '/flight_mode']"
        -p output:=DIR -p compression:=none|zstd|lz4 -p use_sim_time:=true]

Parameters: ``topics`` (string[], empty = all topics), ``exclude`` (string[]), ``output``
(bag directory; default ``rosbag2_YYYY_MM_DD-HH_MM_SS``), ``compression`` (MCAP chunk
compression), ``include_hidden`` (bool), ``queue_depth`` (int, subscription history depth,
default 1000), ``discovery_period`` (s, default 0.1), ``flush_interval`` (s, default 1.0),
``batch_period`` (s, default 0.005: messages queue that long between takes, so the recorder
wakes up some 200 times a second instead of once per message; 0 takes each on arrival),
``chunk_size`` (bytes), ``custom_data`` (string[] of ``key=value``, as rosbag2's
``--custom-data``), ``use_sim_time`` (log times are then the sim time of receipt: the
/clock tick received last before the message, see ReceiptClock).

Topics and types are discovered at run time; each topic is subscribed once a publisher exists,
with ``raw=True`` (the CDR bytes are stored as received) and the QoS rosbag2 would request:
reliable if every publisher is reliable (else best effort), transient local if every
publisher is (else volatile), and a deep KEEP_LAST history. SIGINT or SIGTERM stop it
cleanly: pending messages are drained, the bag is closed, the counts are printed and written
to ``DIR/recording_stats.json``; exit code 0 (1 on an error, e.g. the output exists).
"""

from __future__ import annotations

import bisect
from collections.abc import Callable, Sequence
import importlib
import signal
import sys
import threading
import time
from types import FrameType
from typing import TYPE_CHECKING

from birotor_tools import bag_format
from birotor_tools.bag_reader import BagError
from birotor_tools.bag_writer import BagWriteError, BagWriter, default_bag_name

if TYPE_CHECKING:  # imported where used: importing this module needs no rclpy
    from rclpy.executors import Executor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile
    from rclpy.subscription import Subscription

    from birotor_node_kit.executor import MessageInfo

NODE_NAME = 'recorder'
#: The default batch_period [s] (the module docstring says why).
DEFAULT_BATCH_PERIOD_S = 0.005
#: With use_sim_time, this many messages logged at time 0 (no /clock yet) make a warning.
EARLY_MESSAGES_WARNING = 100


class ReceiptClock:
    """The sim time in force when a message was received, from the /clock ticks' receipts.

    Why: messages are taken some time after they arrive, in batch mode several sim steps
    after, so the node's ROS clock at the take is not the time of their receipt. With it,
    5 ms batches logged the graph's odometry 130 ms before to 140 ms after its stamp, and
    taking each on arrival -20 to +70 ms. Every tick is kept with its DDS reception
    timestamp (wall, ns); a message's log time is the tick received last at or before the
    message. Plain Python; the newest ``keep`` ticks (41 s at 100 Hz) are kept.
    """

    def __init__(self, keep: int = 4096) -> None:
        if keep < 1:
            raise ValueError(f'keep must be >= 1, got {keep}')
        self._keep = keep
        self._received: list[int] = []
        self._sim: list[int] = []

    @property
    def last_received_ns(self) -> int | None:
        """Reception time of the newest tick kept (None before the first)."""
        return self._received[-1] if self._received else None

    def add(self, received_ns: int, sim_ns: int) -> None:
        """A tick of sim time ``sim_ns`` received at ``received_ns`` (any order)."""
        if not self._received or received_ns >= self._received[-1]:
            self._received.append(received_ns)
            self._sim.append(sim_ns)
        else:
            at = bisect.bisect_right(self._received, received_ns)
            self._received.insert(at, received_ns)
            self._sim.insert(at, sim_ns)
        if len(self._received) > 2 * self._keep:
            del self._received[:-self._keep]
            del self._sim[:-self._keep]

    def sim_time_at(self, received_ns: int) -> int | None:
        """The sim time of the tick received last at or before ``received_ns``, or None."""
        at = bisect.bisect_right(self._received, received_ns)
        return self._sim[at - 1] if at else None


def import_message_class(type_name: str) -> type | None:
    """The Python class of 'pkg/msg/Type' (None if the package is not installed)."""
    try:
        package, namespace, name = bag_format.split_type_name(type_name)
        module = importlib.import_module(f'{package}.{namespace}')
        return getattr(module, name)
    except (ImportError, AttributeError, ValueError):
        return None


def qos_profile_to_dict(qos: QoSProfile) -> dict:
    """An rclpy QoSProfile (from endpoint info) as a rosbag2 QoS YAML dict."""
    return bag_format.qos_dict(
        history=qos.history, depth=qos.depth, reliability=qos.reliability,
        durability=qos.durability, deadline_ns=qos.deadline.nanoseconds,
        lifespan_ns=qos.lifespan.nanoseconds, liveliness=qos.liveliness,
        liveliness_lease_duration_ns=qos.liveliness_lease_duration.nanoseconds,
        avoid_ros_namespace_conventions=qos.avoid_ros_namespace_conventions)


def is_hidden_topic(name: str) -> bool:
    """True for the topics ros2 bag leaves out (hidden: a path element starts with '_')."""
    return any(part.startswith('_') for part in name.split('/') if part)


def _make_recorder_class() -> type[Node]:
    from rcl_interfaces.msg import ParameterDescriptor
    from rclpy.clock import Clock, ClockType
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock as ClockMessage

    from birotor_msgs_py.conversions import clock_stamp_ns
    from birotor_msgs_py.samples import InvalidMessageError
    from birotor_node_kit.executor import set_passive, take_queued

    class Recorder(Node):
        """Records to one bag; :meth:`close` finishes it and returns the stats."""

        def __init__(self, **kwargs):
            super().__init__(NODE_NAME, **kwargs)
            dynamic = ParameterDescriptor(dynamic_typing=True)
            self.declare_parameter('topics', None, dynamic)
            self.declare_parameter('exclude', None, dynamic)
            self.declare_parameter('output', '')
            self.declare_parameter('compression', 'none')
            self.declare_parameter('include_hidden', False)
            self.declare_parameter('queue_depth', 1000)
            self.declare_parameter('discovery_period', 0.1)
            self.declare_parameter('flush_interval', 1.0)
            self.declare_parameter('batch_period', DEFAULT_BATCH_PERIOD_S)
            self.declare_parameter('chunk_size', 768 * 1024)
            self.declare_parameter('custom_data', None, dynamic)

            def names(param: str) -> list[str]:
                raw = self.get_parameter(param).value or []
                if isinstance(raw, str):
                    raw = [raw]
                return [n if n.startswith('/') else '/' + n for n in raw if n]

            self.requested = names('topics')
            self.excluded = set(names('exclude'))
            self.include_hidden = bool(self.get_parameter('include_hidden').value)
            self.queue_depth = max(1, int(self.get_parameter('queue_depth').value))
            self.batch_period_s = float(self.get_parameter('batch_period').value)
            if not 0.0 <= self.batch_period_s <= 1.0:
                raise ValueError(f'batch_period must be in [0, 1] s, not {self.batch_period_s}')
            output = self.get_parameter('output').value or default_bag_name()
            custom = self.get_parameter('custom_data').value or []
            if isinstance(custom, str):
                custom = [custom]
            custom_data = {}
            for item in custom:
                key, sep, value = str(item).partition('=')
                if not sep or not key:
                    raise ValueError(f'custom_data entries are key=value, not {item!r}')
                custom_data[key] = value
            self.writer = BagWriter(
                output, compression=str(self.get_parameter('compression').value),
                chunk_size=int(self.get_parameter('chunk_size').value),
                flush_interval_s=float(self.get_parameter('flush_interval').value),
                custom_data=custom_data)
            self._before_clock = 0  # messages received while the sim time was still 0
            self.bag_dir = self.writer.bag_dir
            self._subs = {}
            # Subscriptions made so far: the time source's /clock (with use_sim_time), whose
            # clock gives the log time of a message received before any tick (_log_time_ns).
            for subscription in self.subscriptions:
                self._take_in_batches(subscription)
            # On sim time, a message's log time is that of its receipt (ReceiptClock): every
            # /clock tick is taken with its reception time, by a passive subscription made (in
            # discover) with the reliability of the /clock publishers.
            self._receipt_clock = None
            self._receipt_sub = None
            if self.get_parameter('use_sim_time').value:
                self._receipt_clock = ReceiptClock()
            self._warned: set[str] = set()
            steady = Clock(clock_type=ClockType.STEADY_TIME)
            period = max(0.01, float(self.get_parameter('discovery_period').value))
            self._discovery_timer = self.create_timer(period, self.discover, clock=steady)
            self._flush_timer = self.create_timer(
                max(0.05, self.writer.flush_interval_s / 2), self._maybe_flush, clock=steady)
            self.closed = False
            #: The BagWriteError that stopped the recording (disk full...), or None.
            self.failure: BagWriteError | None = None
            what = ', '.join(self.requested) if self.requested else 'all topics'
            self.get_logger().info(f'recording {what} to {self.bag_dir}')
            self.discover()

        def _maybe_flush(self) -> None:
            try:
                self.writer.maybe_flush()
            except BagWriteError as error:
                self.failure = error

        # ----------------------------------------------------------------- discovery
        def _wanted(self, name: str) -> bool:
            if name in self.excluded:
                return False
            if self.requested:
                return name in self.requested
            return self.include_hidden or not is_hidden_topic(name)

        def discover(self) -> None:
            if self.closed:
                return
            if self._receipt_clock is not None and self._receipt_sub is None:
                self._subscribe_receipt_clock()
            for name, types in self.get_topic_names_and_types():
                if name in self._subs or not self._wanted(name) or not types:
                    continue
                self._subscribe(name, types[0])

        def _subscribe(self, name: str, type_name: str) -> None:
            publishers = self.get_publishers_info_by_topic(name)
            if not publishers:
                return  # only subscribers so far: wait for a publisher to learn its QoS
            cls = import_message_class(type_name)
            if cls is None:
                if name not in self._warned:
                    self._warned.add(name)
                    self.get_logger().warning(
                        f'{name}: type {type_name} is not installed here; not recorded')
                return
            profiles = [p.qos_profile for p in publishers]
            qos = self._qos_for(profiles)
            reliable = qos.reliability == ReliabilityPolicy.RELIABLE
            latched = qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
            type_hash = str(publishers[0].topic_type_hash)
            if type_hash == 'INVALID':
                type_hash = ''
            rec = self.writer.add_topic(name, type_name,
                                        [qos_profile_to_dict(p) for p in profiles], type_hash)
            if len(publishers) == 1:
                rec.sequence_gaps = 0  # one publisher: its sequence numbers reveal losses
            self._subs[name] = self.create_subscription(
                cls, name, self._make_callback(name), qos, raw=True)
            self._take_in_batches(self._subs[name])
            self.get_logger().info(
                f'subscribed to {name} [{type_name}] '
                f'({"reliable" if reliable else "best effort"}'
                f'{", transient local" if latched else ""})')

        def _qos_for(self, offered: Sequence[QoSProfile]) -> QoSProfile:
            """What rosbag2 requests of publishers offering ``offered``: reliable if all
            are, transient local if all are, a deep KEEP_LAST history."""
            reliable = all(p.reliability == ReliabilityPolicy.RELIABLE for p in offered)
            latched = all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in offered)
            return QoSProfile(
                history=HistoryPolicy.KEEP_LAST, depth=self.queue_depth,
                reliability=(ReliabilityPolicy.RELIABLE if reliable
                             else ReliabilityPolicy.BEST_EFFORT),
                durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                            else DurabilityPolicy.VOLATILE))

        def _subscribe_receipt_clock(self) -> None:
            publishers = self.get_publishers_info_by_topic('/clock')
            if not publishers:
                return
            self._receipt_sub = self.create_subscription(
                ClockMessage, '/clock', self._on_clock_tick,
                self._qos_for([p.qos_profile for p in publishers]), raw=True)
            set_passive(self._receipt_sub)  # taken when a message needs it (_log_time_ns)

        def _on_clock_tick(self, data: bytes, info: MessageInfo) -> None:
            received = info.get('received_timestamp')
            try:
                sim_ns = clock_stamp_ns(data)
            except InvalidMessageError as error:
                self.get_logger().warning(f'/clock tick ignored: {error}',
                                          throttle_duration_sec=1.0)
                return
            if received:
                self._receipt_clock.add(received, sim_ns)

        def _log_time_ns(self, info: MessageInfo, clock: Clock) -> int:
            """The log time of a message: on sim time, the tick received last before it
            (ReceiptClock); else, or before any tick, the node's clock now."""
            received = info.get('received_timestamp')
            if self._receipt_sub is not None and received:
                last = self._receipt_clock.last_received_ns
                if last is None or received > last:
                    take_queued(self._receipt_sub)  # ticks not taken yet in this batch
                log_ns = self._receipt_clock.sim_time_at(received)
                if log_ns is not None:
                    return log_ns
            return clock.now().nanoseconds

        def _take_in_batches(self, subscription: Subscription) -> None:
            """With batch_period > 0: a passive subscription (birotor_node_kit.executor), taken
            with everything else queued when spin_until_stopped spins."""
            if self.batch_period_s > 0.0:
                set_passive(subscription)

        def _make_callback(self, topic: str) -> Callable[[bytes, MessageInfo], None]:
            writer = self.writer
            rec = writer.topics[topic]
            clock = self.get_clock()
            logger = self.get_logger()
            last_seq = [None]

            def callback(data: bytes, info: MessageInfo) -> None:  # rclpy passes the info too
                if self.closed:
                    return
                now = self._log_time_ns(info, clock)
                if now == 0:
                    # A simulation's start-up (latched state, log lines, the messages of t = 0)
                    # comes before its first /clock; only many messages mean there is none.
                    self._before_clock += 1
                    if self._before_clock == EARLY_MESSAGES_WARNING:
                        logger.warning(f'{self._before_clock} messages received before the '
                                       'first /clock (use_sim_time): their log time is 0; is '
                                       'anything publishing /clock?')
                seq = info.get('publication_sequence_number')
                if rec.sequence_gaps is not None and seq is not None:
                    if last_seq[0] is not None and seq != last_seq[0] + 1:
                        if self.count_publishers(topic) > 1:
                            # a second publisher: sequences interleave, gaps tell nothing
                            rec.sequence_gaps = None
                        elif seq > last_seq[0] + 1:
                            rec.sequence_gaps += seq - last_seq[0] - 1
                    last_seq[0] = seq
                try:
                    writer.write(topic, data, now, info.get('source_timestamp'), seq)
                except BagWriteError as error:  # the bag is stopped: main says why, once
                    writer.note_received(topic)
                    self.failure = error
                except Exception as exc:  # counted as received, not written
                    writer.note_received(topic)
                    logger.error(f'{topic}: message not written: {exc}',
                                 throttle_duration_sec=1.0)

            return callback

        # --------------------------------------------------------------------- close
        def close(self) -> dict:
            if self.closed:
                return self.writer.stats()
            self.closed = True
            stats = self.writer.close()
            return stats

    return Recorder


_RECORDER_CLASS = None


def recorder_class() -> type:
    """The rclpy Node class (built lazily so that importing this module needs no rclpy)."""
    global _RECORDER_CLASS
    if _RECORDER_CLASS is None:
        _RECORDER_CLASS = _make_recorder_class()
    return _RECORDER_CLASS


def format_stats(stats: dict) -> str:
    """The recording statistics as a table: topic, type, received, written."""
    lines = [f'recorder: bag {stats["bag"]}',
             f'{"topic":<40} {"type":<40} {"received":>9} {"written":>9}']
    for name, t in sorted(stats['topics'].items()):
        lines.append(f'{name:<40} {t["type"]:<40} {t["received"]:>9} {t["written"]:>9}')
    lines.append(f'{"total":<40} {"":<40} {stats["received_total"]:>9} '
                 f'{stats["written_total"]:>9}')
    if stats.get('sequence_gaps_total'):
        lines.append(f'recorder: WARNING: {stats["sequence_gaps_total"]} messages were lost '
                     'before reaching the recorder (gaps in publisher sequence numbers)')
    return '\n'.join(lines)


def spin_until_stopped(node: Node, executor: Executor, stop: threading.Event,
                       drain_idle_s: float = 0.2, drain_max_s: float = 3.0) -> None:
    """Spin ``node`` (a recorder_class() node) until ``stop`` is set, then take what is still
    queued (until idle).

    With a StaticSingleThreadedExecutor and ``node.batch_period_s`` > 0, the recorder's
    subscriptions are passive (Recorder._take_in_batches): messages queue for the batch
    period, and each round takes everything queued on every topic. On this machine a
    wake-up costs about as much CPU as a message, and the recorder receives every message
    of the graph.
    """
    from birotor_node_kit.executor import StaticSingleThreadedExecutor
    batch_s = getattr(node, 'batch_period_s', 0.0)
    if not isinstance(executor, StaticSingleThreadedExecutor):
        batch_s = 0.0  # rclpy's executor ignores passive: one callback per spin_once
    while not stop.is_set():
        if getattr(node, 'failure', None) is not None:
            return  # the bag cannot take more (disk full): nothing to drain into it
        if batch_s > 0.0:
            executor.spin_once(timeout_sec=0.0)  # everything queued, then the next batch
            stop.wait(batch_s)
        else:
            executor.spin_once(timeout_sec=0.05)
    deadline = time.monotonic() + drain_max_s
    last = node.writer.message_count
    idle_since = time.monotonic()
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.02)
        if node.writer.message_count != last:
            last = node.writer.message_count
            idle_since = time.monotonic()
        elif time.monotonic() - idle_since >= drain_idle_s:
            break


def init_with_stop_signals(argv: list[str] | None) -> threading.Event:
    """rclpy.init without rclpy's signal handlers; SIGINT/SIGTERM set the returned event.

    The recorder and the player stop on it themselves (drain, close, report); a second
    signal raises KeyboardInterrupt to stop at once.
    """
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    stop = threading.Event()

    def on_signal(signum: int, _frame: FrameType | None) -> None:
        if stop.is_set():  # second signal: stop now
            raise KeyboardInterrupt
        stop.set()

    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    return stop


def main(args: list[str] | None = None) -> int:
    """``ros2 run birotor_tools record``: record until Ctrl-C or SIGTERM; the exit code."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from birotor_node_kit.executor import make_executor

    argv = sys.argv if args is None else args
    # Our own SIGINT/SIGTERM handlers: stop spinning, drain, close the bag, exit 0.
    stop = init_with_stop_signals(argv)
    node = None
    code = 0
    try:
        node = recorder_class()()
        executor = make_executor()
        executor.add_node(node)
        spin_until_stopped(node, executor, stop)
    except BagError as exc:
        print(f'record: error: {exc}', file=sys.stderr)
        code = 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ValueError as exc:
        print(f'record: error: {exc}', file=sys.stderr)
        code = 2
    finally:
        # closing takes milliseconds: a further Ctrl-C must not cut the summary in half
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        if node is not None:
            try:
                stats = node.close()
                if node.failure is None:
                    print(format_stats(stats), flush=True)
            except Exception as exc:  # a broken disk must not hide behind a traceback
                print(f'record: error while closing the bag: {exc}', file=sys.stderr)
                code = 1
            if node.failure is not None:  # one line: what failed, what is kept, what to do
                print(f'record: error: {node.failure}', file=sys.stderr, flush=True)
                code = 1
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
