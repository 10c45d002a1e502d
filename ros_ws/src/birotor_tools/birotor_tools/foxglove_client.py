"""A minimal Foxglove WebSocket client: what Foxglove's live connection does, from a script.

What Foxglove's live connection does, with the `websockets` package: subprotocol
``foxglove.sdk.v1``; JSON ops for server info, channels, services and status; binary frames
for messages (opcode 1), time (2) and service responses (3); client channels, messages (1)
and service calls (2) the other way. Messages are decoded with their advertised schema by
mcap_ros2 (as Foxglove decodes ``ros2msg`` + ``cdr``).
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable
import json
import struct
import time
from typing import Any

from mcap_ros2._dynamic import generate_dynamic, serialize_dynamic
from websockets.sync.client import connect

SUBPROTOCOL = 'foxglove.sdk.v1'


class FoxgloveClient:
    """A minimal Foxglove WebSocket client (what Foxglove's live connection does)."""

    def __init__(self, url: str, timeout_s: float = 10.0) -> None:
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                self._connection = connect(url, subprotocols=[SUBPROTOCOL], max_size=None,
                                           open_timeout=2.0)
                self.ws = self._connection.__enter__()
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.1)
        self.server_info: dict | None = None
        self.channels: dict[int, dict] = {}
        self.services: dict[str, dict] = {}
        self.statuses: list[str] = []
        self.time_ns: int | None = None
        self.messages: dict[str, list[tuple[int, bytes, float]]] = defaultdict(list)
        self.responses: dict[int, bytes] = {}
        self._subscriptions: dict[int, str] = {}
        self._next = 1

    def topic(self, name: str) -> dict | None:
        """The advertised channel of a topic, None if not (yet) advertised."""
        return next((c for c in self.channels.values() if c['topic'] == name), None)

    def poll(self, seconds: float) -> None:
        """Read everything that comes for ``seconds``."""
        deadline = time.monotonic() + seconds
        while (left := deadline - time.monotonic()) > 0:
            try:
                frame = self.ws.recv(timeout=left)
            except TimeoutError:
                return
            self._handle(frame)

    def wait_for(self, condition: Callable[[], bool], timeout_s: float, what: str) -> None:
        """Read from the server until condition() holds; AssertionError naming what after
        timeout_s."""
        deadline = time.monotonic() + timeout_s
        while not condition():
            if time.monotonic() > deadline:
                raise AssertionError(f'timed out after {timeout_s} s waiting for {what}')
            self.poll(0.05)

    def _handle(self, frame: str | bytes) -> None:
        if isinstance(frame, str):
            op = json.loads(frame)
            kind = op['op']
            if kind == 'serverInfo':
                self.server_info = op
            elif kind == 'advertise':
                self.channels.update({c['id']: c for c in op['channels']})
            elif kind == 'unadvertise':
                for channel_id in op['channelIds']:
                    self.channels.pop(channel_id, None)
            elif kind == 'advertiseServices':
                self.services.update({s['name']: s for s in op['services']})
            elif kind == 'status':
                self.statuses.append(op['message'])
            return
        opcode = frame[0]
        if opcode == 1:  # message data: subscription id, log time, payload
            subscription, log_time = struct.unpack_from('<IQ', frame, 1)
            topic = self._subscriptions.get(subscription)
            if topic is not None:
                self.messages[topic].append((log_time, bytes(frame[13:]), time.monotonic()))
        elif opcode == 2:  # time
            (self.time_ns,) = struct.unpack_from('<Q', frame, 1)
        elif opcode == 3:  # service call response
            _service, call, length = struct.unpack_from('<III', frame, 1)
            self.responses[call] = bytes(frame[13 + length:])

    def subscribe(self, topic: str) -> None:
        """Subscribe to the advertised channel of a topic."""
        channel = self.topic(topic)
        assert channel is not None, f'{topic} not advertised'
        sub = self._next
        self._next += 1
        self._subscriptions[sub] = topic
        self.ws.send(json.dumps({'op': 'subscribe',
                                 'subscriptions': [{'id': sub, 'channelId': channel['id']}]}))

    def advertise(self, topic: str, schema_name: str) -> int:
        """Advertise a client channel on topic; its id."""
        channel = self._next
        self._next += 1
        self.ws.send(json.dumps({'op': 'advertise', 'channels': [
            {'id': channel, 'topic': topic, 'encoding': 'cdr', 'schemaName': schema_name}]}))
        return channel

    def publish(self, channel: int, payload: bytes) -> None:
        """Publish CDR bytes on a client channel."""
        self.ws.send(bytes([1]) + struct.pack('<I', channel) + payload)

    def call(self, service: str, payload: bytes, timeout_s: float = 10.0) -> bytes:
        """Call a service with a CDR request; the CDR response."""
        call = self._next
        self._next += 1
        self.ws.send(bytes([2]) + struct.pack('<III', self.services[service]['id'], call, 3)
                     + b'cdr' + payload)
        self.wait_for(lambda: call in self.responses, timeout_s, f'the answer of {service}')
        return self.responses[call]

    def close(self) -> None:
        """Close the connection (once; again does nothing)."""
        if self._connection is not None:
            self._connection.__exit__(None, None, None)
            self._connection = None

    def vanish(self) -> None:
        """Drop the TCP connection without a close handshake (a client that vanished)."""
        self.ws.socket.close()
        self._connection = None

    def __enter__(self) -> FoxgloveClient:
        return self

    def __exit__(self, *_exc) -> None:
        self.close()


def decoder(channel: dict) -> Callable[[bytes], Any]:
    """Decode a channel's CDR with its advertised schema (mcap_ros2, as Foxglove does)."""
    return generate_dynamic(channel['schemaName'], channel['schema'])[channel['schemaName']]


def encoder(schema_name: str, text: str) -> Callable[[dict], bytes]:
    """A function encoding a dict as CDR with the schema text of schema_name."""
    return serialize_dynamic(schema_name, text)[schema_name]
