"""The start gate of a graph run: the domain free before any node starts, every node and the
recorder discovered before the first step, and then the simulator released.

Two runs on one ROS_DOMAIN_ID break each other (the second one's commands reach the first one's
simulator), so the launcher looks at the domain before it starts anything
(:func:`check_domain_free`) and watches the graph's topics for foreign publishers while the
run starts and flies (:func:`check_no_foreign_publishers`). The simulator starts paused; once
the recorder has subscribed to every recorded topic and every node is discovered
(:func:`wait_for_graph`; a message sent before would be missing from the bag), the launcher
sets its ``paused`` to false (:func:`release_simulator`). Starting every node at once and
gating the first step saves 0.6-0.9 s of a 3 s start-up (docs/performance.md).
"""

from __future__ import annotations

from collections.abc import Sequence
import os
from pathlib import Path
import time
from typing import TYPE_CHECKING

from birotor_msgs_py import topic_names as names
from birotor_msgs_py.topic_names import absolute
from birotor_node_kit.processes import ChildProcess
from birotor_tools.supervision import STOP_REQUESTED, LaunchError, check_alive, wait_for

if TYPE_CHECKING:  # run_monitor's loop uses check_no_foreign_publishers
    from rclpy.node import Node

    from birotor_tools.run_monitor import Monitor

# Topics of the graph (publisher count, subscribers expected besides the recorder and this
# launcher): the launcher waits for all of them before it releases the simulator.
EXPECTED_ENDPOINTS = {absolute(name): counts for name, counts in (
    (names.ODOMETRY, (1, 3)),                # controller, mode manager, planner
    (names.ODOMETRY_GROUND_TRUTH, (1, 0)),
    (names.ROTOR_SPEEDS_APPLIED, (1, 0)),
    (names.ROTOR_SPEEDS_COMMAND, (1, 1)),    # simulator
    (names.FLIGHT_MODE, (1, 2)),             # controller, planner
    (names.TRAJECTORY_SETPOINT, (1, 1)),     # controller
    (names.TRAJECTORY_PATH, (1, 0)),
    (names.CONTROLLER_STATE, (1, 1)),        # mode manager (the failure detector)
    (names.FAILURE_DETECTOR_STATE, (1, 0)),
    (names.FAULT_INJECTED, (1, 1)),          # simulator
    (names.FAULT_TRIGGERED, (1, 0)),
    (names.TOUCHDOWN, (1, 1)),               # mode manager
    (names.VEHICLE_TRANSFORM, (1, 0)),
    (names.VEHICLE_MARKERS, (1, 0)),
    (names.VEHICLE_TRAIL, (1, 0)),
)}

# This launcher's own subscriptions (Monitor)
_LAUNCHER_SUBSCRIPTIONS = {absolute(names.FLIGHT_MODE): 1, absolute(names.VEHICLE_TRANSFORM): 1,
                           absolute(names.TOUCHDOWN): 1}

#: Node names of a run (the launcher's own node included; the composed flight software keeps
#: the names of its nodes).
RUN_NODES = ('scenario_launcher', 'simulator', 'controller', 'mode_manager', 'planner',
             'recorder')

#: Wall seconds the launcher watches the domain before its first node starts. A running
#: graph was seen by the time the launcher's node existed, or 0.05 s later (five tries on the
#: project's 2-CPU machine, shared: Fast DDS on loopback answers a new participant's first
#: announcement at once); a domain still seen empty after this is taken as free.
DOMAIN_SETTLE_S = 0.5

def domain_occupants(node: Node) -> list[str]:
    """What of another run (or a player, or nodes started by hand) ``node`` sees on its
    domain: nodes named as a run's, and publishers on the graph's topics. Subscribers alone
    (an echo, Foxglove) are harmless and not listed."""
    names = [name for name, _namespace in node.get_node_names_and_namespaces()]
    found = []
    for name in RUN_NODES:
        count = names.count(name) - (name == node.get_name())
        if count > 0:
            found.append(f'node /{name}' + (f' (x{count})' if count > 1 else ''))
    found += [f'{count} publisher{"s" if count > 1 else ""} on {topic}'
              for topic in EXPECTED_ENDPOINTS if (count := node.count_publishers(topic))]
    return found


def check_domain_free(monitor: Monitor, settle_s: float = DOMAIN_SETTLE_S) -> None:
    """LaunchError, before this run starts any node, if another graph is on the domain.

    Two launchers on one ROS_DOMAIN_ID break each other: the second one's commands reach the
    first one's simulator (two publishers on /rotor_speeds/command) and its ``paused := false``
    releases the wrong simulator. Discovery needs time, so the domain is watched for
    ``settle_s`` (it ends as soon as something is seen). Two launchers started within that
    time of each other can both find the domain free; the publisher check while the run
    starts and flies (check_no_foreign_publishers) then fails them.
    """
    deadline = time.monotonic() + settle_s
    while True:
        if STOP_REQUESTED.is_set():
            raise KeyboardInterrupt
        found = domain_occupants(monitor.node)
        if found:
            raise LaunchError(
                f"ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '0')} is in use by another "
                f"graph ({', '.join(found)}); no node of this run was started: stop the "
                'other one or choose another ROS_DOMAIN_ID')
        if time.monotonic() >= deadline:
            return
        monitor.spin(0.05)


def check_no_foreign_publishers(node: Node) -> None:
    """LaunchError if a graph topic has more publishers than this run's own.

    Nodes of another run (or a player) on the same ROS_DOMAIN_ID would mix their odometry and
    commands with this run's: a leftover controller once flew a later run off course. Extra
    subscribers (an echo, Foxglove) are harmless and allowed.
    """
    for topic, (publishers, _subscribers) in EXPECTED_ENDPOINTS.items():
        count = node.count_publishers(topic)
        if count > publishers:
            raise LaunchError(
                f'{topic} has {count} publishers where this run has {publishers}: another '
                f"graph or a player runs on ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '0')}"
                " and its messages would mix with this run's; stop it or choose another "
                'ROS_DOMAIN_ID')


def wait_for_graph(monitor: Monitor, recorder_log: Path, recorded: list[str],
                    processes: Sequence[ChildProcess], timeout_s: float = 30.0) -> None:
    """Wait until the recorder has subscribed to, and this launcher sees, every publisher
    and subscriber of the graph's recorded topics (DDS discovery can take a few seconds;
    a message sent before it completes would be missing from the bag)."""
    node = monitor.node
    wanted = {t: c for t, c in EXPECTED_ENDPOINTS.items() if t in recorded}

    def ready() -> bool:
        monitor.spin(0.02)
        check_no_foreign_publishers(node)
        log = recorder_log.read_text(errors='replace') if recorder_log.exists() else ''
        for topic, (publishers, subscribers) in wanted.items():
            if f'subscribed to {topic} ' not in log:
                return False
            if node.count_publishers(topic) < publishers:
                return False
            if node.count_subscribers(topic) < \
                    subscribers + 1 + _LAUNCHER_SUBSCRIPTIONS.get(topic, 0):
                return False
        return True
    wait_for(ready, timeout_s, 'the nodes and the recorder to discover each other',
              processes)


def release_simulator(monitor: Monitor, processes: Sequence[ChildProcess],
                       timeout_s: float = 30.0) -> None:
    """Set the simulator's 'paused' to false (it was started paused): the clock starts.

    The simulator still waits for its odometry subscribers and its settle time itself.
    """
    from rcl_interfaces.srv import SetParameters

    from birotor_node_kit.node_support import (
        call_service,
        set_parameters_refusal,
        set_parameters_request,
    )
    client = monitor.node.create_client(SetParameters, '/simulator/set_parameters')
    try:
        response = call_service(client, set_parameters_request({'paused': False}),
                                lambda: monitor.spin(0.02), timeout_s,
                                check=lambda: check_alive(processes))
    except TimeoutError as error:
        raise LaunchError(f'{error} (the simulator, to set paused := false)') from None
    finally:
        monitor.node.destroy_client(client)
    refusal = set_parameters_refusal(response)
    if refusal is not None:
        raise LaunchError(f'the simulator refused to start: {refusal}')
