"""StaticSingleThreadedExecutor: every kind of entity runs, passive subscriptions, changes.

In-process, over real DDS (loopback, the run's domain): a publisher node spun by rclpy's own
executor and a node under test spun by the static executor, each in its own Context.
"""

from __future__ import annotations

import threading
import time

import pytest
from rcl_interfaces.srv import ListParameters as Trigger  # any request/response service
import rclpy
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray, String

from birotor_node_kit.executor import (
    EXECUTOR_ENV,
    StaticSingleThreadedExecutor,
    make_executor,
    missing_rclpy_internals,
    set_passive,
    take_queued,
)
from birotor_testing import ensure_test_environment

QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


class Side:
    """A Context, a node and an executor, torn down in reverse order."""

    def __init__(self, name: str, executor_class=SingleThreadedExecutor, **kwargs) -> None:
        ensure_test_environment()
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = Node(name, context=self.context)
        self.executor = executor_class(context=self.context, **kwargs)
        self.executor.add_node(self.node)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def sides():
    made: list[Side] = []

    def make(name: str, executor_class=SingleThreadedExecutor, **kwargs) -> Side:
        made.append(Side(name, executor_class, **kwargs))
        return made[-1]

    yield make
    for side in reversed(made):
        side.close()


def spin_until(side: Side, condition, timeout_s: float = 10.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, 'condition not reached in time'
        side.executor.spin_once(timeout_sec=0.05)


def settle(side: Side) -> None:
    """Spin until a round waits its whole timeout (start-up guard triggers are consumed)."""
    for _ in range(50):
        started = time.monotonic()
        side.executor.spin_once(0.1)
        if time.monotonic() - started >= 0.09:
            return
    raise AssertionError('the executor never became idle')


def matched_publisher(side: Side, topic: str, under_test: Side, msg_type=String):
    publisher = side.node.create_publisher(msg_type, topic, QOS)
    spin_until(under_test, lambda: publisher.get_subscription_count() > 0)
    return publisher


def test_subscription_timer_and_message_info(sides):
    source = sides('source')
    node = sides('under_test', StaticSingleThreadedExecutor)
    received, infos, ticks = [], [], []
    node.node.create_subscription(String, 'chatter', lambda m: received.append(m.data), QOS)
    node.node.create_subscription(String, 'chatter', lambda data, info: infos.append(
        (data, info)), QOS, raw=True)
    node.node.create_timer(0.01, lambda: ticks.append(time.monotonic()))
    publisher = matched_publisher(source, 'chatter', node)
    for index in range(20):
        publisher.publish(String(data=f'm{index}'))
    spin_until(node, lambda: len(received) == 20 and len(infos) == 20)
    assert received == [f'm{index}' for index in range(20)]
    assert all(isinstance(data, bytes) for data, _ in infos)
    assert all('publication_sequence_number' in info for _, info in infos)
    spin_until(node, lambda: len(ticks) >= 10)


@pytest.mark.parametrize('static_side', ['server', 'client'])
def test_service_round_trip(sides, static_side):
    """A service on the static executor answers (services are polled every
    slow_poll_period_s); a client on it gets its future completed."""
    def executor_of(side: str) -> dict:
        if side == static_side:
            return {'executor_class': StaticSingleThreadedExecutor, 'slow_poll_period_s': 0.05}
        return {}

    server = sides('server', **executor_of('server'))
    client_side = sides('client', **executor_of('client'))
    server.node.create_service(
        Trigger, 'ping', lambda _req, res: setattr(res.result, 'names', ['pong']) or res)
    client = client_side.node.create_client(Trigger, 'ping')
    answered = threading.Event()

    def spin_server() -> None:
        deadline = time.monotonic() + 20.0
        while not answered.is_set() and time.monotonic() < deadline:
            server.executor.spin_once(0.05)

    spinner = threading.Thread(target=spin_server, daemon=True)
    spinner.start()
    assert client.wait_for_service(timeout_sec=10.0)
    future = client.call_async(Trigger.Request())
    client_side.executor.spin_until_future_complete(future, timeout_sec=10.0)
    answered.set()
    spinner.join()
    assert future.done() and future.result().result.names == ['pong']


def test_passive_subscription_does_not_wake_but_runs_first(sides):
    source = sides('source')
    # A long slow poll: nothing but the timeout or an active message ends a wait.
    node = sides('under_test', StaticSingleThreadedExecutor, slow_poll_period_s=30.0)
    order: list[str] = []
    passive = node.node.create_subscription(String, 'setpoint',
                                            lambda m: order.append('p:' + m.data), QOS)
    node.node.create_subscription(String, 'odometry', lambda m: order.append('a:' + m.data), QOS)
    set_passive(passive)
    passive_pub = matched_publisher(source, 'setpoint', node)
    active_pub = matched_publisher(source, 'odometry', node)
    settle(node)

    passive_pub.publish(String(data='1'))
    time.sleep(0.3)  # delivered by now (loopback)
    started = time.monotonic()
    wakes = node.executor.wake_count
    node.executor.spin_once(0.5)
    assert time.monotonic() - started >= 0.45, 'a passive message woke the executor'
    assert node.executor.wake_count == wakes + 1, 'one wait, ended by its timeout'
    assert order == ['p:1'], 'the passive message is taken when the executor wakes'

    passive_pub.publish(String(data='2'))
    passive_pub.publish(String(data='3'))
    time.sleep(0.3)
    active_pub.publish(String(data='x'))
    started = time.monotonic()
    spin_until(node, lambda: 'a:x' in order, timeout_s=5.0)
    assert time.monotonic() - started < 2.0
    assert order[1:] == ['p:2', 'p:3', 'a:x'], 'all queued passive messages, then the active'

    set_passive(passive, False)  # active again: it wakes the executor
    order.clear()
    passive_pub.publish(String(data='4'))
    spin_until(node, lambda: order == ['p:4'], timeout_s=5.0)


def test_take_queued_takes_everything(sides):
    source = sides('source')
    node = sides('under_test', StaticSingleThreadedExecutor)
    got: list[list[float]] = []
    sub = node.node.create_subscription(Float64MultiArray, 'cmd',
                                        lambda m: got.append(list(m.data)), QOS)
    publisher = matched_publisher(source, 'cmd', node, Float64MultiArray)
    for value in range(5):
        publisher.publish(Float64MultiArray(data=[float(value)]))
    deadline = time.monotonic() + 5.0
    while len(got) < 5 and time.monotonic() < deadline:
        take_queued(sub)
        time.sleep(0.01)
    assert got == [[0.0], [1.0], [2.0], [3.0], [4.0]]
    assert take_queued(sub) == 0
    for value in range(5, 8):
        publisher.publish(Float64MultiArray(data=[float(value)]))
    time.sleep(0.3)  # delivered by now (loopback)
    assert take_queued(sub, limit=2) == 2, 'at most limit messages per call'
    assert take_queued(sub) == 1 and got[-1] == [7.0]


def test_entity_destroyed_in_a_callback_and_one_created(sides):
    source = sides('source')
    node = sides('under_test', StaticSingleThreadedExecutor)
    seen: list[str] = []
    later: list[str] = []
    subscription = None

    def once(message: String) -> None:
        seen.append(message.data)
        node.node.destroy_subscription(subscription)
        node.node.create_subscription(String, 'after', lambda m: later.append(m.data), QOS)

    subscription = node.node.create_subscription(String, 'before', once, QOS)
    publisher = matched_publisher(source, 'before', node)
    rebuilds = node.executor.rebuild_count
    publisher.publish(String(data='a'))
    spin_until(node, lambda: seen == ['a'])
    after = matched_publisher(source, 'after', node)
    publisher.publish(String(data='b'))  # nobody subscribes any more
    after.publish(String(data='c'))
    spin_until(node, lambda: later == ['c'])
    assert seen == ['a']
    assert node.executor.rebuild_count > rebuilds


def test_coroutine_callback_runs_to_completion(sides):
    source = sides('source')
    node = sides('under_test', StaticSingleThreadedExecutor)
    done: list[str] = []

    async def handler(message: String) -> None:
        done.append(message.data)

    node.node.create_subscription(String, 'async', handler, QOS)
    matched_publisher(source, 'async', node).publish(String(data='ok'))
    spin_until(node, lambda: done == ['ok'])


def test_a_task_awaiting_a_future_does_not_keep_the_executor_awake(sides):
    from rclpy.task import Future

    node = sides('under_test', StaticSingleThreadedExecutor, slow_poll_period_s=30.0)
    future = Future()
    steps: list[str] = []

    async def waits() -> None:
        steps.append('started')
        await future
        steps.append('finished')

    node.executor.create_task(waits)
    settle(node)  # runs the task to its await, then idles
    assert steps == ['started']
    started = time.monotonic()
    node.executor.spin_once(0.3)
    assert time.monotonic() - started >= 0.25, 'a waiting task made spin_once busy'
    node.node.create_timer(0.05, lambda: future.done() or future.set_result(True))
    spin_until(node, lambda: steps == ['started', 'finished'], timeout_s=5.0)


def test_callback_exception_propagates(sides):
    node = sides('under_test', StaticSingleThreadedExecutor)

    def fail() -> None:
        raise RuntimeError('boom')

    node.node.create_timer(0.01, fail)
    with pytest.raises(RuntimeError, match='boom'):
        for _ in range(100):
            node.executor.spin_once(0.05)


def test_context_shutdown_ends_spin(sides):
    node = sides('under_test', StaticSingleThreadedExecutor)
    outcome: list[str] = []

    def spin() -> None:
        try:
            node.executor.spin()
            outcome.append('returned')
        except ExternalShutdownException:
            outcome.append('external shutdown')

    thread = threading.Thread(target=spin, daemon=True)
    thread.start()
    time.sleep(0.2)
    rclpy.shutdown(context=node.context)
    thread.join(timeout=5.0)
    assert not thread.is_alive()
    assert outcome in (['returned'], ['external shutdown'])


def test_make_executor_choice(sides, monkeypatch):
    context = sides('context_only').context
    monkeypatch.delenv(EXECUTOR_ENV, raising=False)
    assert type(make_executor(context)) is StaticSingleThreadedExecutor
    monkeypatch.setenv(EXECUTOR_ENV, 'rclpy')
    assert type(make_executor(context)) is SingleThreadedExecutor
    monkeypatch.setenv(EXECUTOR_ENV, 'fast')
    with pytest.raises(ValueError, match=EXECUTOR_ENV):
        make_executor(context)
    with pytest.raises(ValueError, match='slow_poll_period_s'):
        StaticSingleThreadedExecutor(context=context, slow_poll_period_s=float('nan'))


def test_the_rclpy_internals_the_executor_relies_on_are_there(sides):
    # Fails when an rclpy update renames or removes a private part the static executor uses:
    # the message names each one (RCLPY_INTERNALS), so that the executor is fixed, not guessed.
    context = sides('context_only').context
    missing = missing_rclpy_internals(context)
    assert missing == [], f'rclpy changed; the static executor relies on: {missing}'


def test_without_an_internal_the_nodes_fall_back_to_rclpys_executor(sides, monkeypatch,
                                                                      capsys):
    from rclpy.task import Future
    context = sides('context_only').context
    monkeypatch.delenv(EXECUTOR_ENV, raising=False)
    monkeypatch.delattr(Future, '_set_executor')
    assert missing_rclpy_internals(context) == ['rclpy.task.Future._set_executor']
    assert type(make_executor(context)) is SingleThreadedExecutor
    assert 'rclpy.task.Future._set_executor' in capsys.readouterr().err


@pytest.mark.parametrize('first', ['a', 'b'])
def test_callbacks_of_nodes_added_first_run_first(sides, first):
    """rclpy keeps an executor's nodes in a set; this one runs the ready callbacks of the
    node added first first (the container adds the time-critical controller first)."""
    source = sides('source')
    under_test = sides('holder', StaticSingleThreadedExecutor, slow_poll_period_s=30.0)
    order: list[str] = []
    nodes = {name: Node(f'node_{name}', context=under_test.context) for name in 'ab'}
    try:
        for name in (first, 'b' if first == 'a' else 'a'):
            nodes[name].create_subscription(String, 'both', lambda _m, n=name: order.append(n),
                                            QOS)
            under_test.executor.add_node(nodes[name])
        publisher = source.node.create_publisher(String, 'both', QOS)
        spin_until(under_test, lambda: publisher.get_subscription_count() == 2)
        settle(under_test)
        publisher.publish(String(data='x'))
        spin_until(under_test, lambda: len(order) == 2)
        assert order == [first, 'b' if first == 'a' else 'a']
    finally:
        for node in nodes.values():
            under_test.executor.remove_node(node)
            node.destroy_node()
