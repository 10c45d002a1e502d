"""``foxglove_bridge`` node: the running graph, live in Foxglove, over the Foxglove SDK's server.

    ros2 run birotor_tools foxglove_bridge [--ros-args -p port:=8765 -p address:=127.0.0.1
        -p topics:="['*']" -p client_publish_topics:="['/motor_failure/motor_number']"
        -p services:="['/inject_fault', '/disarm']" -p max_queue:=1024]

Then open ``ws://127.0.0.1:8765`` in Foxglove (Open connection > Foxglove WebSocket) or
Lichtblick. The WebSocket protocol is the ``foxglove-sdk`` package's server
(``foxglove.start_server``, subprotocol ``foxglove.sdk.v1``); this node only maps the ROS graph
onto it, the way foxglove_bridge (C++) does:

* every ``discovery_period_s`` the graph's topics are read; each (topic, type) the ``topics``
  allow-list admits becomes one channel with encoding ``cdr`` and the ``ros2msg`` schema text
  the recorder writes into bags (bag_format.MessageDefinitionSource, one implementation);
  topics that vanish are unadvertised;
* a topic is subscribed in ROS (``raw=True``: the CDR bytes go to the client untouched) only
  while at least one client subscribes to its channel (counted per client), and unsubscribed
  when the last one leaves; the message callback hands the bytes to the SDK and never logs
  (a log line would go to /rosout, which may itself be bridged);
* the sim time of the newest /clock tick is the server's time (``Capability.Time``), and each
  message's log time is the sim time of its receipt (the recorder's ReceiptClock, so the same
  times as in the bag), so Foxglove's clock and plots follow the simulation (or a bag played
  with ``publish_clock``; without any /clock, the wall time); a client's topics are subscribed
  once /clock is followed;
* clients may publish on the ``client_publish_topics`` allow-list only (CDR, the type the graph
  has on that topic) and call the ROS services of the ``services`` allow-list (CDR request and
  response, ``ros2msg`` schemas from the ``.srv`` file).

Slow clients never slow the graph: the SDK keeps at most ``max_queue`` messages per client and
drops the oldest; the bridge's ROS subscriptions are best effort on volatile topics (no
acknowledgements back to the publishers), passive, and taken in batches every
``batch_period_s`` (one wake-up per batch, not per message); nothing in a ROS callback waits
for a client. The recorder is a separate subscriber, unaffected.

The ROS-free part (channel table, subscription counts, publish and service allow-lists) is
plain Python on the ``foxglove`` package; the node class is built lazily (:func:`bridge_class`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
import fnmatch
import queue
import threading
import time
from typing import TYPE_CHECKING

from birotor_tools import bag_format

if TYPE_CHECKING:  # imported where used: the ROS-free part needs neither rclpy nor the node
    import foxglove
    from foxglove._foxglove_py import BaseChannel
    from foxglove.websocket import ChannelView, Client, ClientChannel
    from rclpy.client import Client as ServiceClient
    from rclpy.node import Node
    from rclpy.subscription import Subscription

    from birotor_node_kit.executor import MessageInfo
    from birotor_node_kit.parameters import ParameterSpec

NODE_NAME = 'foxglove_bridge'
DEFAULT_PORT = 8765
DEFAULT_ADDRESS = '127.0.0.1'
#: The PX4-Gazebo-style propeller-failure trigger the simulator listens to.
MOTOR_FAILURE_TOPIC = '/motor_failure/motor_number'
CLOCK_TOPIC = '/clock'
MESSAGE_ENCODING = bag_format.MESSAGE_ENCODING  # 'cdr'
#: Messages are taken in batches this often [s] (a wake-up per message costs CPU).
DEFAULT_BATCH_PERIOD_S = 0.02
#: History of the bridge's subscriptions: a batch period's messages at many times real time.
STREAM_DEPTH = 100


def absolute_name(name: str) -> str:
    """'/name' for 'name' (the graph runs in the root namespace)."""
    name = str(name).strip()
    return name if name.startswith('/') else '/' + name


def allowed(name: str, patterns: Iterable[str]) -> bool:
    """True if ``name`` matches one of ``patterns`` (exact names or fnmatch globs: '*')."""
    return any(fnmatch.fnmatchcase(name, absolute_name(p) if p != '*' else '*')
               for p in patterns)


@dataclass(frozen=True)
class BridgeConfig:
    """What the bridge serves (the node's parameters, validated)."""

    address: str = DEFAULT_ADDRESS
    port: int = DEFAULT_PORT                       # 0: any free port
    topics: tuple[str, ...] = ('*',)               # allow-list of served topics (globs)
    exclude: tuple[str, ...] = ()                  # never served (globs)
    client_publish_topics: tuple[str, ...] = (MOTOR_FAILURE_TOPIC,)
    services: tuple[str, ...] = ('/inject_fault', '/disarm')
    max_queue: int = 1024                          # messages buffered per client
    discovery_period_s: float = 1.0                # s between graph scans
    batch_period_s: float = DEFAULT_BATCH_PERIOD_S  # s between takes (0: each on arrival)
    service_timeout_s: float = 5.0                 # s a client's service call may take

    def __post_init__(self) -> None:
        if not self.address:
            raise ValueError("parameter 'address' must not be empty")
        if not 0 <= int(self.port) <= 65535:
            raise ValueError(f"parameter 'port' = {self.port}; valid: in [0, 65535]")
        if int(self.max_queue) < 1:
            raise ValueError(f"parameter 'max_queue' = {self.max_queue}; valid: >= 1")
        if not 0.0 <= self.batch_period_s <= 1.0:
            raise ValueError(f"parameter 'batch_period_s' = {self.batch_period_s}; valid: in "
                             '[0, 1] s')
        if not self.discovery_period_s > 0.0:
            raise ValueError(f"parameter 'discovery_period_s' = {self.discovery_period_s}; "
                             'valid: > 0')
        for pattern in self.client_publish_topics:
            if any(c in pattern for c in '*?['):
                raise ValueError("parameter 'client_publish_topics' takes exact topic names, "
                                 f'not patterns: {pattern!r}')

    def serves(self, topic: str) -> bool:
        """Whether ``topic`` is served (allow-listed, not excluded, not hidden)."""
        if any(part.startswith('_') for part in topic.split('/') if part):
            return False
        return allowed(topic, self.topics) and not allowed(topic, self.exclude)


# ------------------------------------------------------------------------------------------
# Channels: one per (topic, type), with the bag's schema text
# ------------------------------------------------------------------------------------------

ChannelKey = tuple[str, str]  # (topic, 'pkg/msg/Type')


class ChannelTable:
    """The server's channels, kept equal to the graph's (topic, type) pairs.

    ``context`` is the foxglove Context of this bridge's server (one per bridge: no global
    channel registry is shared between bridges or tests). ``warn`` is told once per topic
    whose type has no installed definition (it is advertised schemaless, as foxglove_bridge
    does; Foxglove lists it but cannot decode it).
    """

    def __init__(self, context: foxglove.Context,
                 definitions: bag_format.MessageDefinitionSource | None = None,
                 warn: Callable[[str], None] | None = None) -> None:
        self._context = context
        self._definitions = definitions or bag_format.MessageDefinitionSource()
        self._warn = warn or (lambda _text: None)
        self._lock = threading.Lock()
        self._channels: dict[ChannelKey, BaseChannel] = {}
        self._by_id: dict[int, ChannelKey] = {}

    def schema(self, type_name: str) -> foxglove.Schema | None:
        """The foxglove Schema of a type: the recorder's (encoding, text), or None."""
        import foxglove
        encoding, text = self._definitions.get_full_text(type_name)
        if encoding == 'unknown':
            return None
        return foxglove.Schema(name=type_name, encoding=encoding, data=text.encode('utf-8'))

    def update(self, graph: Iterable[ChannelKey]) -> tuple[list[ChannelKey], list[ChannelKey]]:
        """Advertise the pairs new in ``graph``, close those gone; (added, removed)."""
        wanted = set(graph)
        with self._lock:
            removed = [key for key in self._channels if key not in wanted]
            gone = [self._channels.pop(key) for key in removed]
            for key in removed:
                self._by_id = {i: k for i, k in self._by_id.items() if k != key}
        # Closed outside the lock: closing unsubscribes the clients, whose callbacks
        # (on_unsubscribe) look channels up in this table.
        for channel in gone:
            channel.close()
        added = []
        for key in sorted(wanted):
            with self._lock:
                if key in self._channels:
                    continue
            schema = self.schema(key[1])
            if schema is None:
                self._warn(f'{key[0]}: no definition installed for {key[1]}; served '
                           'without a schema')
            # The SDK's channel of this bridge's Context (foxglove.Channel would also enter it
            # in a process-wide registry, and refuses a schemaless binary channel).
            channel = self._context._create_channel(key[0], message_encoding=MESSAGE_ENCODING,
                                                    schema=schema)
            with self._lock:
                self._channels[key] = channel
                self._by_id[channel.id()] = key
            added.append(key)
        return added, removed

    def channel(self, key: ChannelKey) -> BaseChannel | None:
        """The channel of ``key`` or None."""
        with self._lock:
            return self._channels.get(key)

    def key_of(self, channel_id: int) -> ChannelKey | None:
        """The (topic, type) of a channel id, or None (closed or not ours)."""
        with self._lock:
            return self._by_id.get(channel_id)

    def keys(self) -> list[ChannelKey]:
        """The advertised channels' keys."""
        with self._lock:
            return sorted(self._channels)

    def close(self) -> None:
        """Unadvertise every channel."""
        self.update(())


class SubscriptionCounts:
    """Which clients subscribe to which channel: a ROS subscription lives while one does.

    As foxglove_bridge's createOrIncrementSubscription / removeOrDecrementSubscription: the
    first client of a channel makes it wanted, the last one leaving makes it unwanted.
    Thread-safe (the SDK calls its listener from its own threads).
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._clients: dict[int, set[int]] = {}

    def subscribe(self, client_id: int, channel_id: int) -> bool:
        """Count a subscription; True if it is the channel's first."""
        with self._lock:
            clients = self._clients.setdefault(channel_id, set())
            first = not clients
            clients.add(client_id)
            return first

    def unsubscribe(self, client_id: int, channel_id: int) -> bool:
        """Drop a subscription; True if it was the channel's last."""
        with self._lock:
            clients = self._clients.get(channel_id)
            if not clients or client_id not in clients:
                return False
            clients.discard(client_id)
            if clients:
                return False
            del self._clients[channel_id]
            return True

    def wanted(self) -> set[int]:
        """Channel ids with at least one subscribed client."""
        with self._lock:
            return set(self._clients)


class ClientPublishing:
    """Client-advertised channels, admitted only on the allow-list and with the graph's type.

    ``graph_type(topic)`` gives the type the graph has on a topic (None if it has none yet);
    a client channel is refused when its topic is not allow-listed, its encoding is not CDR or
    its schema name differs from the graph's type (a publisher of another type would not
    match the graph's subscribers). Thread-safe.
    """

    def __init__(self, allow: Iterable[str], graph_type: Callable[[str], str | None]) -> None:
        self._allow = {absolute_name(t) for t in allow}
        self._graph_type = graph_type
        self._lock = threading.Lock()
        self._channels: dict[tuple[int, int], ChannelKey] = {}

    def advertise(self, client_id: int, channel_id: int, topic: str, encoding: str,
                  schema_name: str) -> str | None:
        """Admit a client channel; None if admitted, else why it is refused."""
        topic = absolute_name(topic)
        if topic not in self._allow:
            return (f'client publishing on {topic} is not allowed (allowed: '
                    f'{", ".join(sorted(self._allow)) or "none"})')
        if encoding != MESSAGE_ENCODING:
            return f'client channel on {topic}: encoding {encoding!r}, only cdr is accepted'
        try:
            package, namespace, name = bag_format.split_type_name(schema_name)
        except ValueError:
            return f'client channel on {topic}: invalid schema name {schema_name!r}'
        type_name = f'{package}/{namespace}/{name}'
        expected = self._graph_type(topic)
        if expected is not None and expected != type_name:
            return f'client channel on {topic}: type {type_name}, the graph has {expected}'
        with self._lock:
            if (client_id, channel_id) in self._channels:
                return f'client channel {channel_id} on {topic} is already advertised'
            self._channels[(client_id, channel_id)] = (topic, type_name)
        return None

    def unadvertise(self, client_id: int, channel_id: int) -> None:
        """Forget a client's channel."""
        with self._lock:
            self._channels.pop((client_id, channel_id), None)

    def lookup(self, client_id: int, channel_id: int) -> ChannelKey | None:
        """The (topic, type) of a client's channel, None if unknown."""
        with self._lock:
            return self._channels.get((client_id, channel_id))

    def topics(self) -> set[ChannelKey]:
        """Every (topic, type) a client publishes on."""
        with self._lock:
            return set(self._channels.values())


def service_schema(definitions: bag_format.MessageDefinitionSource,
                   service_type: str) -> foxglove.ServiceSchema:
    """The foxglove ServiceSchema of 'pkg/srv/Type': CDR request and response with their
    ``ros2msg`` texts (named pkg/srv/Type_Request and _Response, as rosidl names them)."""
    import foxglove
    request_text, response_text = definitions.get_service_texts(service_type)

    def half(suffix: str, text: str) -> foxglove.MessageSchema:
        return foxglove.MessageSchema(encoding=MESSAGE_ENCODING, schema=foxglove.Schema(
            name=f'{service_type}_{suffix}', encoding=bag_format.SCHEMA_ENCODING_MSG,
            data=text.encode('utf-8')))

    return foxglove.ServiceSchema(name=service_type, request=half('Request', request_text),
                                  response=half('Response', response_text))


class BridgeListener:
    """The SDK's ServerListener: counts subscriptions and client channels, queues the work
    for the ROS thread and wakes it (``wake``); publishes client messages at once.

    Runs on the SDK's threads: nothing here creates or destroys ROS entities.
    """

    def __init__(self, channels: ChannelTable, counts: SubscriptionCounts,
                 publishing: ClientPublishing, wake: Callable[[], None],
                 publish: Callable[[str, bytes], bool],
                 status: Callable[[str], None]) -> None:
        self.channels = channels
        self.counts = counts
        self.publishing = publishing
        self.work: queue.SimpleQueue = queue.SimpleQueue()
        self._wake = wake
        self._publish = publish
        self._status = status
        self.client_messages = 0
        self.client_messages_dropped = 0

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        """A client subscribed to a channel (SDK callback)."""
        if self.counts.subscribe(client.id, channel.id):
            self.work.put(('subscribe', channel.id))
            self._wake()

    def on_unsubscribe(self, client: Client, channel: ChannelView) -> None:
        """A client unsubscribed from a channel (SDK callback)."""
        if self.counts.unsubscribe(client.id, channel.id):
            self.work.put(('unsubscribe', channel.id))
            self._wake()

    def on_client_advertise(self, client: Client, channel: ClientChannel) -> None:
        """A client advertised a channel to publish on (SDK callback)."""
        refusal = self.publishing.advertise(client.id, channel.id, channel.topic,
                                            channel.encoding, channel.schema_name)
        if refusal is not None:
            self._status(refusal)
            return
        self.work.put(('publisher', self.publishing.lookup(client.id, channel.id)))
        self._wake()

    def on_client_unadvertise(self, client: Client, client_channel_id: int) -> None:
        """A client withdrew a channel (SDK callback)."""
        self.publishing.unadvertise(client.id, client_channel_id)

    def on_message_data(self, client: Client, client_channel_id: int, data: bytes) -> None:
        """A client published a message (SDK callback)."""
        key = self.publishing.lookup(client.id, client_channel_id)
        if key is None:
            self.client_messages_dropped += 1  # not admitted (the refusal was sent)
        elif self._publish(key[0], data):
            self.client_messages += 1
        else:  # its publisher is still being made in the ROS thread: published from there
            self.work.put(('message', (key, bytes(data))))
            self._wake()


# ------------------------------------------------------------------------------------------
# The node
# ------------------------------------------------------------------------------------------

def _parameter_table() -> tuple[ParameterSpec, ...]:
    from birotor_node_kit.parameters import ParameterSpec
    d = BridgeConfig()
    return (
        ParameterSpec('address', d.address, 'address the WebSocket server binds (127.0.0.1: '
                      'this machine only)'),
        ParameterSpec('port', d.port, 'WebSocket port (0: any free port, logged)', '', 0,
                      65535),
        ParameterSpec('topics', list(d.topics), "topics served (exact names or globs, '*' = "
                      'all)'),
        ParameterSpec('exclude', [''], "topics never served (exact names or globs; [''] = "
                      'none)'),
        ParameterSpec('client_publish_topics', list(d.client_publish_topics),
                      "topics a client may publish on (exact names; [''] = none)"),
        ParameterSpec('services', list(d.services), "ROS services a client may call ([''] = "
                      'none); served once they exist in the graph'),
        ParameterSpec('max_queue', d.max_queue, 'messages buffered per client; the oldest is '
                      'dropped when a client is slower', '', 1, 1_000_000),
        ParameterSpec('discovery_period_s', d.discovery_period_s,
                      'wall time between scans of the graph', 's', 0.05, 60.0),
        ParameterSpec('batch_period_s', d.batch_period_s,
                      'messages are taken in batches this often (0: each on arrival); each '
                      'is stamped with the sim time of its receipt either way', 's', 0.0, 1.0),
        ParameterSpec('service_timeout_s', d.service_timeout_s,
                      "longest wait for a ROS service's answer to a client's call", 's', 0.1,
                      60.0),
    )


def config_from_parameters(values: dict) -> BridgeConfig:
    """BridgeConfig from the declared parameters (ParameterError naming a bad one)."""
    from birotor_node_kit.parameters import ParameterError

    def names(key: str) -> tuple[str, ...]:
        return tuple(str(v) for v in values[key] if str(v).strip())

    try:
        return BridgeConfig(
            address=values['address'], port=values['port'], topics=names('topics'),
            exclude=names('exclude'), client_publish_topics=tuple(
                absolute_name(t) for t in names('client_publish_topics')),
            services=tuple(absolute_name(s) for s in names('services')),
            max_queue=values['max_queue'], discovery_period_s=values['discovery_period_s'],
            batch_period_s=values['batch_period_s'],
            service_timeout_s=values['service_timeout_s'])
    except ValueError as error:
        raise ParameterError(str(error)) from None


def _make_bridge_class() -> type[Node]:
    import foxglove
    from foxglove.websocket import Capability, StatusLevel
    from rclpy.clock import Clock, ClockType
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.serialization import deserialize_message, serialize_message
    from rosgraph_msgs.msg import Clock as ClockMessage

    from birotor_msgs_py.conversions import clock_stamp_ns
    from birotor_msgs_py.samples import InvalidMessageError
    from birotor_node_kit.executor import set_passive, take_queued
    from birotor_node_kit.node_support import declare_parameters, log_at_exit
    from birotor_tools.record_node import ReceiptClock, import_message_class

    def import_service_class(type_name: str) -> type | None:
        return import_message_class(type_name)  # 'pkg/srv/Type' imports the same way

    class FoxgloveBridge(Node):
        """Serves the graph on a Foxglove WebSocket server; :meth:`close` stops it."""

        def __init__(self, **kwargs) -> None:
            super().__init__(NODE_NAME, **kwargs)
            self.config = config_from_parameters(declare_parameters(self, _parameter_table()))
            self._definitions = bag_format.MessageDefinitionSource()
            self._warned: set[str] = set()
            self.foxglove_context = foxglove.Context()
            self.channels = ChannelTable(self.foxglove_context, self._definitions, self._warn_once)
            self.counts = SubscriptionCounts()
            self._graph_types: dict[str, str] = {}
            self.publishing = ClientPublishing(self.config.client_publish_topics,
                                               self._graph_types.get)
            self._ros_subscriptions: dict[ChannelKey, object] = {}
            self._ros_publishers: dict[str, object] = {}
            self._service_clients: dict[str, object] = {}
            self._clock_subscription = None
            self._batch_timer = None
            self._clock_since = 0.0
            self._pending: set[ChannelKey] = set()  # asked for, waiting for /clock
            self._receipt_clock = ReceiptClock()
            self.sim_time_ns = 0
            self.messages_sent = 0
            self.closed = False
            self._served_services: set[str] = set()
            self._work_guard = self.create_guard_condition(self._do_work)
            self.listener = BridgeListener(
                self.channels, self.counts, self.publishing, self._work_guard.trigger,
                self._publish_from_client, self._status)
            self.server = foxglove.start_server(
                name='birotor', host=self.config.address, port=self.config.port,
                capabilities=[Capability.ClientPublish, Capability.Services, Capability.Time],
                supported_encodings=[MESSAGE_ENCODING], server_listener=self.listener,
                context=self.foxglove_context, message_backlog_size=self.config.max_queue)
            self.port = self.server.port
            steady = Clock(clock_type=ClockType.STEADY_TIME)
            self.create_timer(self.config.discovery_period_s, self.discover, clock=steady)
            self.discover()
            self.get_logger().info(
                f'Foxglove WebSocket server on ws://{self.config.address}:{self.port} '
                f'({len(self.channels.keys())} topics so far; clients may publish on '
                f'{", ".join(self.config.client_publish_topics) or "nothing"})')

        # ------------------------------------------------------------- helpers
        def _warn_once(self, text: str) -> None:
            if text not in self._warned:
                self._warned.add(text)
                self.get_logger().warning(text)

        def _status(self, text: str) -> None:
            """A refusal: to the clients (Foxglove shows it) and to the log."""
            self.server.publish_status(text, StatusLevel.Warning)
            self._warn_once(text)

        # ----------------------------------------------------------- discovery
        def discover(self) -> None:
            if self.closed:
                return
            graph = []
            types: dict[str, str] = {}
            for name, type_names in self.get_topic_names_and_types():
                for type_name in type_names:
                    types.setdefault(name, type_name)
                    if self.config.serves(name):
                        graph.append((name, type_name))
            # updated in place, never emptied: the SDK's threads read it (ClientPublishing)
            self._graph_types.update(types)
            for gone in set(self._graph_types) - set(types):
                self._graph_types.pop(gone, None)
            # Publishers for the allow-listed topics the graph has, made ahead of any client:
            # matched by the time a client publishes, so that its first message is not lost.
            for topic in self.config.client_publish_topics:
                if topic in types:
                    self._make_publisher(topic, types[topic])
            _added, removed = self.channels.update(graph)
            for key in removed:
                self._unsubscribe(key)
            self._discover_services()

        def _discover_services(self) -> None:
            wanted = {}
            for name, type_names in self.get_service_names_and_types():
                if name in self.config.services and type_names:
                    wanted[name] = type_names[0]
            for name in sorted(set(self._served_services) - set(wanted)):
                self.server.remove_services([name])
                self._served_services.discard(name)
            for name, type_name in sorted(wanted.items()):
                if name in self._served_services:
                    continue
                cls = import_service_class(type_name)
                if cls is None:
                    self._warn_once(f'service {name}: type {type_name} is not installed here')
                    continue
                try:
                    schema = service_schema(self._definitions, type_name)
                except bag_format.DefinitionNotFoundError:
                    self._warn_once(f'service {name}: no .srv definition for {type_name}')
                    continue
                client = self._service_clients.get(name) or self.create_client(cls, name)
                self._service_clients[name] = client
                self.server.add_services([foxglove.Service(
                    name=name, schema=schema, handler=self._service_handler(name, cls, client))])
                self._served_services.add(name)

        # ------------------------------------------- work queued by the listener
        def _do_work(self) -> None:
            """Runs in the ROS thread: subscriptions and publishers the clients asked for."""
            while True:
                try:
                    what, item = self.listener.work.get_nowait()
                except queue.Empty:
                    break
                if what == 'subscribe':
                    key = self.channels.key_of(item)
                    if key is not None and item in self.counts.wanted():
                        self._pending.add(key)
                elif what == 'unsubscribe':
                    key = self.channels.key_of(item)
                    if key is not None and item not in self.counts.wanted():
                        self._pending.discard(key)
                        self._unsubscribe(key)
                elif what == 'publisher' and item is not None:
                    self._make_publisher(*item)
                elif what == 'message':
                    (topic, type_name), data = item
                    self._make_publisher(topic, type_name)
                    if self._publish_from_client(topic, data):
                        self.listener.client_messages += 1
                    else:
                        self.listener.client_messages_dropped += 1
            self._update_clock_subscription()
            self._subscribe_pending()

        def _subscribe_pending(self) -> None:
            """Subscribe what clients asked for once /clock is followed (its first tick
            came, or none is published, or 1 s passed): a message received before the first
            tick would have no sim time of receipt."""
            if not self._pending or self._clock_subscription is None:
                return
            if self._receipt_clock.last_received_ns is None and \
                    self.count_publishers(CLOCK_TOPIC) and \
                    time.monotonic() - self._clock_since < 1.0:
                return  # the batch timer calls again
            for key in sorted(self._pending):
                self._subscribe(key)
            self._pending.clear()

        def _qos_for(self, topic: str) -> QoSProfile:
            """Reliable + transient local for latched topics (their last state comes on
            subscribing), best effort + volatile for streams (no acknowledgements back to the
            publishers: a slow bridge costs them nothing); a history that holds a batch."""
            offered = [p.qos_profile for p in self.get_publishers_info_by_topic(topic)]
            latched = bool(offered) and all(
                p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in offered)
            reliable = latched and all(
                p.reliability == ReliabilityPolicy.RELIABLE for p in offered)
            return QoSProfile(
                history=HistoryPolicy.KEEP_LAST, depth=STREAM_DEPTH,
                reliability=(ReliabilityPolicy.RELIABLE if reliable
                             else ReliabilityPolicy.BEST_EFFORT),
                durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                            else DurabilityPolicy.VOLATILE))

        def _subscribe(self, key: ChannelKey) -> None:
            if key in self._ros_subscriptions:
                return
            cls = import_message_class(key[1])
            if cls is None:
                self._warn_once(f'{key[0]}: type {key[1]} is not installed here; no data')
                return
            channel = self.channels.channel(key)
            if channel is None:
                return
            self._ros_subscriptions[key] = self._batched(self.create_subscription(
                cls, key[0], self._message_handler(channel, key[0] == CLOCK_TOPIC),
                self._qos_for(key[0]), raw=True))

        def _unsubscribe(self, key: ChannelKey) -> None:
            subscription = self._ros_subscriptions.pop(key, None)
            if subscription is not None:
                self.destroy_subscription(subscription)

        def _batched(self, subscription: Subscription) -> Subscription:
            """With batch_period_s > 0, a passive subscription (birotor_node_kit.executor):
            taken, with all the others, when the batch timer wakes the node, instead of one
            wake-up per message (a wake-up costs about a message's CPU on this machine)."""
            if self.config.batch_period_s > 0.0:
                set_passive(subscription)
            return subscription

        def _update_clock_subscription(self) -> None:
            """/clock (server time, log times) and the batch timer live while any client
            subscribes to anything."""
            need = bool(self.counts.wanted()) and not self.closed
            if need and self._clock_subscription is None:
                self._clock_subscription = self._batched(self.create_subscription(
                    ClockMessage, CLOCK_TOPIC, self._on_clock,
                    QoSProfile(depth=STREAM_DEPTH, reliability=ReliabilityPolicy.BEST_EFFORT),
                    raw=True))
                self._clock_since = time.monotonic()
                # Wakes the node for the passive subscriptions (a batch) and the pending ones.
                self._batch_timer = self.create_timer(
                    self.config.batch_period_s or DEFAULT_BATCH_PERIOD_S,
                    self._subscribe_pending, clock=Clock(clock_type=ClockType.STEADY_TIME))
            elif not need and self._clock_subscription is not None:
                self.destroy_subscription(self._clock_subscription)
                self._clock_subscription = None
                if self._batch_timer is not None:
                    self.destroy_timer(self._batch_timer)
                    self._batch_timer = None

        def _make_publisher(self, topic: str, type_name: str) -> None:
            if topic in self._ros_publishers:
                return
            cls = import_message_class(type_name)
            if cls is None:
                self._status(f'client channel on {topic}: type {type_name} is not installed')
                return
            self._ros_publishers[topic] = (type_name, cls, self.create_publisher(
                cls, topic, QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)))
            self.get_logger().info(f'clients may now publish on {topic} [{type_name}]')

        # ----------------------------------------------------- the hot paths
        def _on_clock(self, data: bytes, info: MessageInfo) -> None:
            try:
                stamp = clock_stamp_ns(data)
            except InvalidMessageError:
                return  # no log here (see the module docstring)
            received = info.get('received_timestamp')
            if received:
                self._receipt_clock.add(received, stamp)
            if stamp > self.sim_time_ns:
                self.sim_time_ns = stamp
                self.server.broadcast_time(stamp)

        def _log_time_ns(self, info: MessageInfo) -> int | None:
            """The sim time in force when a message was received (the recorder's rule,
            ReceiptClock): taken in batches, its take time would be up to a batch late."""
            received = info.get('received_timestamp')
            if not received or self._clock_subscription is None:
                return self.sim_time_ns
            last = self._receipt_clock.last_received_ns
            if last is None or received > last:
                take_queued(self._clock_subscription)  # ticks not taken yet in this batch
                if self._receipt_clock.last_received_ns is None:
                    return None  # no /clock (a bag played without it): the wall time
            sim_ns = self._receipt_clock.sim_time_at(received)
            return self.sim_time_ns if sim_ns is None else sim_ns

        def _message_handler(self, channel: BaseChannel,
                             is_clock: bool) -> Callable[[bytes, MessageInfo], None]:
            log = channel.log

            def handler(data: bytes, info: MessageInfo) -> None:
                # The bytes as received, stamped with the sim time of their receipt; the SDK
                # queues them per client (bounded, oldest dropped) and never blocks. No
                # logging here.
                if is_clock:
                    self._on_clock(data, info)
                log(data, self._log_time_ns(info))
                self.messages_sent += 1
            return handler

        def _publish_from_client(self, topic: str, data: bytes) -> bool:
            """On the SDK's thread: publish a client's CDR message (checked by decoding)."""
            entry = self._ros_publishers.get(topic)
            if entry is None or self.closed:
                return False
            _type_name, cls, publisher = entry
            try:
                deserialize_message(bytes(data), cls)
            except Exception:  # malformed CDR: refused, not published
                return False
            publisher.publish(bytes(data))
            return True

        def _service_handler(self, name: str, cls: type, client: ServiceClient
                             ) -> Callable[[foxglove.ServiceRequest], bytes]:
            timeout_s = self.config.service_timeout_s

            def handler(request: foxglove.ServiceRequest) -> bytes:
                """On the SDK's thread: forward a CDR request, wait for the answer."""
                if request.encoding != MESSAGE_ENCODING:
                    raise ValueError(f'{name}: request encoding {request.encoding!r}; '
                                     'only cdr is accepted')
                message = deserialize_message(bytes(request.payload), cls.Request)
                if not client.service_is_ready():
                    raise RuntimeError(f'{name}: the service is not available')
                done = threading.Event()
                future = client.call_async(message)
                future.add_done_callback(lambda _f: done.set())
                if not done.wait(timeout_s):
                    client.remove_pending_request(future)
                    raise TimeoutError(f'{name}: no answer within {timeout_s:g} s')
                self.get_logger().info(f'{name} called from Foxglove: {future.result()}')
                return serialize_message(future.result())
            return handler

        # ---------------------------------------------------------------- close
        def close(self) -> None:
            """Stop the server (always) and drop the subscriptions."""
            if self.closed:
                return
            self.closed = True
            self.server.stop()
            for key in list(self._ros_subscriptions):
                self._unsubscribe(key)

        def destroy_node(self) -> None:
            self.close()
            log_at_exit(self, f'{self.messages_sent} messages handed to clients, '
                              f'{self.listener.client_messages} client messages published '
                              f'({self.listener.client_messages_dropped} refused)')
            super().destroy_node()

    return FoxgloveBridge


_BRIDGE_CLASS = None


def bridge_class() -> type:
    """The rclpy Node class (built lazily: importing this module needs no rclpy)."""
    global _BRIDGE_CLASS
    if _BRIDGE_CLASS is None:
        _BRIDGE_CLASS = _make_bridge_class()
    return _BRIDGE_CLASS


def main(args: list[str] | None = None) -> int:
    """``ros2 run birotor_tools foxglove_bridge``: serve the graph until Ctrl-C; the exit code."""
    from birotor_node_kit.node_support import spin_node
    return spin_node(lambda: bridge_class()(), args)


if __name__ == '__main__':
    raise SystemExit(main())
