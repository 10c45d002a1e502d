"""A single-threaded executor that builds its wait list once, not on every callback.

Why: rclpy's SingleThreadedExecutor rebuilds the whole wait set (every subscription, timer,
service, guard and event of every node, each entered as a context manager) and wraps each
callback in a Task coroutine, on every spin_once. We measured about 300 us of CPU per
callback for that on this 2-core machine (a ping-pong of Odometry / Float64MultiArray between
two processes: 445 us of CPU per round trip with SingleThreadedExecutor, 139 us when the
subscription is taken from a reused wait set). The lock-step graph runs some twenty
callbacks per control step across its processes, so the executor alone was most of the
graph's CPU.

This executor is rclcpp's StaticSingleThreadedExecutor idea for rclpy: the entities of its
nodes are collected once and again only when the executor's guard condition fires, which
rclpy does on add_node / remove_node and on every create_* / destroy_* of a node. Each
spin_once then waits on the kept lists and calls ready callbacks directly, in the order
timers, passive subscriptions (see set_passive), subscriptions, services, clients, guard
conditions, waitables (rclpy's order, with the passive ones added).

What it supports: subscriptions (raw or not, with or without MessageInfo), timers (wall, steady
and ROS time), services, clients (their futures), guard conditions, waitables (e.g. QoS event
handlers) and tasks (create_task; coroutine callbacks). Callback groups are not consulted:
with one thread every callback already runs alone. The stock executor stays one environment
variable away: ``BIROTOR_EXECUTOR=rclpy`` (see :func:`make_executor`).
"""

from __future__ import annotations

from collections.abc import Callable
import inspect
import itertools
import os
import sys
import time

from rclpy.context import Context
from rclpy.event_handler import EventHandler
from rclpy.executors import (
    Executor,
    ExternalShutdownException,
    SingleThreadedExecutor,
    timeout_sec_to_nsec,
)
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.subscription import Subscription
from rclpy.task import Future, Task
from rclpy.waitable import NumberOfEntities

EXECUTOR_ENV = 'BIROTOR_EXECUTOR'
EXECUTOR_CHOICES = ('static', 'rclpy')

#: The message info rclpy passes a two-argument subscription callback: source_timestamp,
#: received_timestamp [ns], publication_sequence_number, reception_sequence_number.
MessageInfo = dict[str, int]


class StaticSingleThreadedExecutor(Executor):
    """Runs callbacks in the spinning thread from a wait list rebuilt only on change.

    ``slow_poll_period_s``: services (the parameter services, inject_fault, ...) and QoS event
    handlers are operator-rate, yet they were two thirds of a node's wait set (a controller
    node: 4 subscriptions, 2 timers, 7 services, 14 QoS events), and adding and checking the
    events alone cost some 25 us per wait in Python. They are waited on at most every
    ``slow_poll_period_s`` (wall time), so a service answers within that period;
    subscriptions, timers, clients, guard conditions and other waitables are waited on every
    time. 0 waits on everything always.
    """

    def __init__(self, *, context: Context | None = None,
                 slow_poll_period_s: float = 0.05) -> None:
        super().__init__(context=context)
        if not slow_poll_period_s >= 0.0:
            raise ValueError(f'slow_poll_period_s must be >= 0, got {slow_poll_period_s}')
        self._slow_poll_ns = int(slow_poll_period_s * 1e9)
        self._next_slow_poll_ns = 0
        self._wait_set = None
        self._subscriptions: list = []
        self._timers: list = []
        self._services: list = []
        self._clients: list = []
        self._guards: list = []
        self._waitables: list = []
        self._events: list = []
        self._changes = 0  # entity changes seen (wake() and the guard): the lists are stale
        self._built_at_changes = -1  # ... unless they were built at this count
        self.rebuild_count = 0
        self.callbacks_run = 0
        self.wake_count = 0  # waits that returned (something ready, or the timeout)
        self._started_tasks: set[int] = set()
        self._added: dict = {}  # node -> when it was added (a count)
        self._add_count = itertools.count()

    def wake(self) -> None:
        """Something changed (entities created or destroyed, node added): rebuild the lists."""
        self._changes += 1
        super().wake()

    def add_node(self, node: Node) -> bool:
        """Add a node; the callbacks of nodes added earlier run first when both are ready."""
        added = super().add_node(node)
        if added:
            self._added[node] = next(self._add_count)
        return added

    def remove_node(self, node: Node) -> None:
        """Remove the node; its entities leave the wait list at the next spin."""
        super().remove_node(node)
        self._added.pop(node, None)

    def _rebuild(self) -> None:
        # rclpy keeps the nodes in a set; here they keep the order they were added in, so that
        # a composed process runs its most urgent node's callbacks first (the container adds
        # the controller first: it is on the simulator's critical path).
        nodes = sorted(self.get_nodes(), key=lambda n: self._added.get(n, -1))
        self._subscriptions = [s for n in nodes for s in n.subscriptions]
        self._timers = [t for n in nodes for t in n.timers]
        self._services = [s for n in nodes for s in n.services]
        self._clients = [c for n in nodes for c in n.clients]
        self._guards = [g for n in nodes for g in n.guards]
        waitables = [w for n in nodes for w in n.waitables]
        self._events = [w for w in waitables if isinstance(w, EventHandler)]
        self._waitables = [w for w in waitables if not isinstance(w, EventHandler)]
        count = NumberOfEntities(len(self._subscriptions), len(self._guards) + 2,
                                 len(self._timers), len(self._clients), len(self._services))
        for waitable in waitables:
            count += waitable.get_num_entities()
        self._wait_set = _rclpy.WaitSet(
            count.num_subscriptions, count.num_guard_conditions, count.num_timers,
            count.num_clients, count.num_services, count.num_events, self._context.handle)
        self._built_at_changes = self._changes
        self._next_slow_poll_ns = 0
        self.rebuild_count += 1

    def spin_once(self, timeout_sec: float | None = None) -> None:
        """Wait up to ``timeout_sec`` (forever if None or negative) and run what is ready."""
        self._spin_once_impl(timeout_sec)

    def spin_once_until_future_complete(self, future: Future,
                                        timeout_sec: float | None = None) -> None:
        """Spin once, returning early when the future completes (rclpy's signature)."""
        future.add_done_callback(lambda _: self.wake())
        if not future.done():
            self._spin_once_impl(getattr(timeout_sec, 'timeout', timeout_sec))

    def _spin_once_impl(self, timeout_sec: float | None) -> None:
        if self._is_shutdown:
            return
        if self._run_tasks():
            return
        if self._changes != self._built_at_changes:
            self._rebuild()
        timeout_ns = timeout_sec_to_nsec(timeout_sec)
        now_ns = time.monotonic_ns()
        slow = now_ns >= self._next_slow_poll_ns
        if slow:
            self._next_slow_poll_ns = now_ns + self._slow_poll_ns
        elif self._services or self._events:
            # the slow entities are not in this wait: wake up in time for their next poll
            until_poll = self._next_slow_poll_ns - now_ns
            timeout_ns = until_poll if timeout_ns < 0 else min(timeout_ns, until_poll)

        wait_set = self._wait_set
        wait_set.clear_entities()
        for sub in self._subscriptions:
            if getattr(sub, PASSIVE_ATTRIBUTE, False):
                continue
            wait_set.add_subscription(sub.handle)
        for timer in self._timers:
            wait_set.add_timer(timer.handle)
        for client in self._clients:
            wait_set.add_client(client.handle)
        for guard in self._guards:
            wait_set.add_guard_condition(guard.handle)
        wait_set.add_guard_condition(self._guard.handle)
        wait_set.add_guard_condition(self._sigint_gc.handle)
        for waitable in self._waitables:
            waitable.add_to_wait_set(wait_set)
        if slow:
            for service in self._services:
                wait_set.add_service(service.handle)
            for event in self._events:
                event.add_to_wait_set(wait_set)

        wait_set.wait(timeout_ns)
        self.wake_count += 1
        if self._is_shutdown:
            return
        if not self._context.ok():
            raise ExternalShutdownException()

        ready_timers = wait_set.get_ready_entities('timer')
        ready_subs = wait_set.get_ready_entities('subscription')
        ready_clients = wait_set.get_ready_entities('client')
        ready_guards = wait_set.get_ready_entities('guard_condition')
        ready_waitables = [w for w in self._waitables if w.is_ready(wait_set)]
        if slow:
            ready_services = wait_set.get_ready_entities('service')
            ready_waitables += [e for e in self._events if e.is_ready(wait_set)]
        else:
            ready_services = ()
        if self._guard.handle.pointer in ready_guards:
            self._changes += 1  # add_node, remove_node, create_*, destroy_*, a new task
        # A callback below may destroy an entity of these lists (wake() counts it): the rest of
        # this round is then skipped; what was ready and not taken is ready again next time.
        changes = self._changes
        for timer in self._timers:
            if timer.handle.pointer in ready_timers and timer.handle.is_timer_ready():
                timer.handle.call_timer()
                self._call(timer.callback)
                if self._changes != changes:
                    return
        # Passive subscriptions first (everything they queued), so that the callback of the
        # message that woke us sees them.
        for sub in self._subscriptions:
            if getattr(sub, PASSIVE_ATTRIBUTE, False):
                take_queued(sub, call=self._call)
                if self._changes != changes:
                    return
        for sub in self._subscriptions:
            if sub.handle.pointer in ready_subs:
                take_queued(sub, limit=1, call=self._call)
                if self._changes != changes:
                    return
        if ready_services:
            for service in self._services:
                if service.handle.pointer in ready_services:
                    request, header = service.handle.service_take_request(
                        service.srv_type.Request)
                    if header is not None:
                        self.callbacks_run += 1
                        response = service.callback(request, service.srv_type.Response())
                        service.send_response(response, header)
                    if self._changes != changes:
                        return
        for client in self._clients:
            if client.handle.pointer in ready_clients:
                header, response = client.handle.take_response(client.srv_type.Response)
                if header is not None:
                    try:
                        future = client.get_pending_request(header.request_id.sequence_number)
                    except KeyError:
                        continue  # the request was cancelled
                    future._set_executor(self)
                    future.set_result(response)
        for guard in self._guards:
            if guard.handle.pointer in ready_guards and guard.callback is not None:
                self._call(guard.callback)
        for waitable in ready_waitables:
            data = waitable.take_data()
            for future in waitable._futures:
                future._set_executor(self)
            self._call(waitable.execute, data)
        if self._tasks:
            self._run_tasks()  # what a client response or a callback of this round unblocked

    def _call(self, callback: Callable[..., object], *args: object) -> None:
        """Call a callback; a coroutine (async callback) becomes a task run to its first await."""
        self.callbacks_run += 1
        result = callback(*args)
        if inspect.iscoroutine(result):
            task = Task(result, executor=self)
            with self._tasks_lock:
                self._tasks.append((task, None, None))
            self._run_tasks()

    def _run_tasks(self) -> bool:
        """Advance the pending tasks once (rclpy's executor does the same).

        True if a task ran for the first time or finished: work was done, spin_once need not
        wait. A task that is still awaiting something does not count, so that it cannot keep
        the executor from sleeping.
        """
        with self._tasks_lock:
            tasks = [task for task, _, _ in self._tasks if not task.done()]
            self._tasks = [(task, None, None) for task in tasks]
        progressed = False
        for task in tasks:
            if not task.executing() and not task.done():
                first = id(task) not in self._started_tasks
                self._started_tasks.add(id(task))
                task()
                if task.done():
                    self._started_tasks.discard(id(task))
                    progressed = True
                    if task.exception() is not None:
                        raise task.exception()
                elif first:
                    progressed = True
        return progressed


PASSIVE_ATTRIBUTE = 'birotor_passive'


def set_passive(subscription: Subscription, passive: bool = True) -> None:
    """Let a subscription's messages not wake the executor (StaticSingleThreadedExecutor).

    Why: on this machine a process's wake-up costs about as much CPU as a callback, and in
    the lock-step graph some inputs (the controller's setpoint and mode, stamped two periods
    ahead) are only needed when another message (the odometry) arrives. A passive
    subscription is not waited on; whatever it queued is taken, and its callback called,
    each time the executor wakes for something else, before the callbacks of that round.
    Its history depth must hold what arrives between two wake-ups. Other executors ignore
    the mark (the subscription then simply wakes them).
    """
    setattr(subscription, PASSIVE_ATTRIBUTE, passive)


def take_queued(subscription: Subscription, limit: int | None = None,
                call: Callable[..., object] | None = None) -> int:
    """Take the messages queued on ``subscription`` and call its callback; the count.

    At most ``limit`` messages (default: the subscription's history depth), so that a
    publisher faster than the callback cannot keep the executor in here. ``call(callback,
    *args)`` makes the call (the executor's, which also runs async callbacks); by default
    the callback is called directly.
    """
    if limit is None:
        limit = max(1, int(subscription.qos_profile.depth or 1))
    message_only = subscription._callback_type is Subscription.CallbackType.MessageOnly
    count = 0
    while count < limit:
        taken = subscription.handle.take_message(subscription.msg_type, subscription.raw)
        if taken is None:
            break
        count += 1
        args = (taken[0],) if message_only else taken
        if call is None:
            subscription.callback(*args)
        else:
            call(subscription.callback, *args)
    return count


#: The parts of rclpy that are not its public API and that StaticSingleThreadedExecutor uses:
#: (owner, attribute). Instance attributes of rclpy's Executor are checked on an instance.
RCLPY_INTERNALS = (
    ('rclpy Executor instance', '_tasks'), ('rclpy Executor instance', '_tasks_lock'),
    ('rclpy Executor instance', '_is_shutdown'), ('rclpy Executor instance', '_guard'),
    ('rclpy Executor instance', '_sigint_gc'), ('rclpy Executor instance', '_context'),
    ('rclpy.task.Future', '_set_executor'), ('rclpy.waitable.Waitable instance', '_futures'),
    ('rclpy.subscription.Subscription.CallbackType', 'MessageOnly'),
    ('_rclpy.WaitSet', 'add_subscription'), ('_rclpy.WaitSet', 'add_timer'),
    ('_rclpy.WaitSet', 'add_client'), ('_rclpy.WaitSet', 'add_service'),
    ('_rclpy.WaitSet', 'add_guard_condition'), ('_rclpy.WaitSet', 'clear_entities'),
    ('_rclpy.WaitSet', 'wait'), ('_rclpy.WaitSet', 'get_ready_entities'),
    ('_rclpy.Subscription', 'take_message'), ('_rclpy.Service', 'service_take_request'),
    ('_rclpy.Client', 'take_response'), ('_rclpy.Timer', 'is_timer_ready'),
    ('_rclpy.Timer', 'call_timer'), ('_rclpy.GuardCondition', 'pointer'),
)


def missing_rclpy_internals(context: Context | None = None) -> list[str]:
    """The entries of RCLPY_INTERNALS this rclpy lacks ('owner.attribute'); [] when all are there.

    ``context``: an initialised rclpy Context to build the probe Executor in (the default
    context otherwise, which must then be initialised).
    """
    from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
    from rclpy.task import Future
    from rclpy.waitable import Waitable
    probe = Executor(context=context)
    try:
        owners = {
            'rclpy Executor instance': probe,
            'rclpy.task.Future': Future,
            'rclpy.waitable.Waitable instance': Waitable(MutuallyExclusiveCallbackGroup()),
            'rclpy.subscription.Subscription.CallbackType': getattr(
                Subscription, 'CallbackType', None),
            **{f'_rclpy.{name}': getattr(_rclpy, name, None) for name in (
                'WaitSet', 'Subscription', 'Service', 'Client', 'Timer', 'GuardCondition')},
        }
        return [f'{owner}.{attribute}' for owner, attribute in RCLPY_INTERNALS
                if not hasattr(owners[owner], attribute)]
    finally:
        probe.shutdown()


def make_executor(context: Context | None = None) -> Executor:
    """The executor the birotor nodes spin in: static unless ``BIROTOR_EXECUTOR=rclpy``.

    The one seam between the nodes and StaticSingleThreadedExecutor: if this rclpy lacks an
    internal it relies on (missing_rclpy_internals), rclpy's own SingleThreadedExecutor is
    used instead, with a warning naming what changed (the graph then needs about 2.5 times
    the CPU per step: docs/performance.md).
    """
    choice = os.environ.get(EXECUTOR_ENV, 'static') or 'static'
    if choice not in EXECUTOR_CHOICES:
        raise ValueError(f'{EXECUTOR_ENV}={choice!r}: expected one of {EXECUTOR_CHOICES}')
    if choice == 'rclpy':
        return SingleThreadedExecutor(context=context)
    missing = missing_rclpy_internals(context)
    if missing:
        print('[WARN] birotor executor: this rclpy lacks ' + ', '.join(missing)
              + "; using rclpy's SingleThreadedExecutor", file=sys.stderr, flush=True)
        return SingleThreadedExecutor(context=context)
    return StaticSingleThreadedExecutor(context=context)
