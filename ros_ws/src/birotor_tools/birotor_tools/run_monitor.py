"""The run monitor: the launcher's own node, and the loop that watches a run to its end.

The monitor subscribes to the flight mode, the vehicle transform and the touchdown (not the
odometry: the 10 Hz transform is enough for progress and costs far less); :func:`supervise`
spins it, prints a progress line every second (sim time, mode, distance to the landing
point), fails the run when sim time stops, and ends it 1 s of sim time after DISARMED or at
the scenario's duration.
"""

from __future__ import annotations

from collections.abc import Sequence
import math
import time
from typing import TYPE_CHECKING

from birotor_node_kit.processes import ChildProcess
from birotor_tools.scenario import Scenario
from birotor_tools.start_gate import check_no_foreign_publishers
from birotor_tools.supervision import LaunchError, check_alive

if TYPE_CHECKING:  # imported where used: the launcher imports this module before rclpy
    from geometry_msgs.msg import TransformStamped

    from birotor_msgs.msg import Touchdown

MODE_NAMES = {0: 'NOMINAL', 1: 'FAILURE_DETECTED', 2: 'EMERGENCY_LANDING', 3: 'LANDED',
              4: 'DISARMED', 5: 'RECOVERY'}


class Monitor:
    """The launcher's own node: flight mode, vehicle transform and touchdown, for progress."""

    def __init__(self) -> None:
        from geometry_msgs.msg import TransformStamped
        import rclpy

        from birotor_msgs.msg import FlightMode, Touchdown
        from birotor_msgs_py import topics
        from birotor_node_kit.executor import make_executor, set_passive
        self._rclpy = rclpy
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('scenario_launcher', context=self.context)
        self.executor = make_executor(context=self.context)
        self.executor.add_node(self.node)
        self.mode = None
        self.mode_stamp_s = 0.0
        self.disarmed_at_s: float | None = None
        self.time_s = 0.0
        self.position = None
        self.touchdown = None
        self.first_seen: tuple[float, float] | None = None  # (wall, sim) of the first step
        self.last_seen: tuple[float, float] | None = None
        # The mode heartbeat comes every control period: it is taken when the monitor wakes
        # (every spin timeout, or for the transform) instead of waking it (set_passive).
        set_passive(self.node.create_subscription(FlightMode, topics.FLIGHT_MODE,
                                                  self._on_mode, topics.QOS_LATCHED_STREAM,
                                                  raw=True))
        # The 10 Hz transform is enough for progress and costs far less than odometry.
        self.node.create_subscription(TransformStamped, topics.VEHICLE_TRANSFORM,
                                      self._on_transform, topics.QOS_STREAM)
        self.node.create_subscription(Touchdown, topics.TOUCHDOWN, self._on_touchdown,
                                      topics.QOS_LATCHED)

    def _on_mode(self, message: bytes) -> None:
        from birotor_msgs_py.conversions import flight_mode_sample
        from birotor_msgs_py.samples import InvalidMessageError
        try:
            heartbeat = flight_mode_sample(message)
        except InvalidMessageError:
            return  # the nodes themselves log what they reject; progress goes on without it
        stamp = heartbeat.stamp_ns * 1e-9
        if stamp >= self.mode_stamp_s:
            self.mode, self.mode_stamp_s = heartbeat.mode, stamp
            if heartbeat.mode == 4 and self.disarmed_at_s is None:
                self.disarmed_at_s = stamp

    def _on_transform(self, message: TransformStamped) -> None:
        self.time_s = message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
        now = time.monotonic()
        if self.first_seen is None:
            self.first_seen = (now, self.time_s)
        self.last_seen = (now, self.time_s)
        p = message.transform.translation
        self.position = (p.x, p.y, p.z)

    def _on_touchdown(self, message: Touchdown) -> None:
        self.touchdown = message

    def stepping_real_time_factor(self) -> float | None:
        """Sim seconds per wall second from the first step seen to the last (the stepping
        alone, without start-up and shutdown); None before two steps were seen."""
        if self.first_seen and self.last_seen and self.last_seen[0] > self.first_seen[0]:
            return ((self.last_seen[1] - self.first_seen[1])
                    / (self.last_seen[0] - self.first_seen[0]))
        return None

    def spin(self, seconds: float) -> None:
        """Run the ready callbacks, waiting up to seconds for one."""
        self.executor.spin_once(timeout_sec=seconds)

    def close(self) -> None:
        """Destroy the node and shut its context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)


def supervise(scenario: Scenario, processes: Sequence[ChildProcess], monitor: Monitor,
               timeout_s: float) -> str | None:
    """Spin until the run ends; None when it ended normally, else why it failed."""
    last_print = 0.0
    last_progress = (time.monotonic(), -1.0)
    landing = scenario.landing_point_m
    while True:
        monitor.spin(0.05)
        check_alive(processes)
        now = time.monotonic()
        if monitor.time_s != last_progress[1]:
            last_progress = (now, monitor.time_s)
        elif now - last_progress[0] > timeout_s:
            raise LaunchError(f'no progress of sim time for {timeout_s:g} s of wall time '
                              f'(stuck at t = {monitor.time_s:.2f} s)')
        if now - last_print >= 1.0:
            last_print = now
            check_no_foreign_publishers(monitor.node)
            print(progress_line(monitor.time_s, monitor.mode, monitor.position, landing),
                  flush=True)
        if monitor.time_s >= scenario.duration_s - 1e-9:
            return None
        if monitor.disarmed_at_s is not None and monitor.time_s >= monitor.disarmed_at_s + 1.0:
            return None


def progress_line(time_s: float, mode: int | None,
                  position: tuple[float, float, float] | None,
                  landing: tuple[float, float, float]) -> str:
    """One progress line; '-' for what has not been received yet (the first second)."""
    distance = f'{math.dist(position, landing):6.3f} m' if position is not None else '     - m'
    return (f'  t = {time_s:7.2f} s  mode {MODE_NAMES.get(mode, "-"):18}'
            f'  distance to landing point {distance}')


def wall_phases(start: float, first_seen: tuple[float, float] | None,
                last_seen: tuple[float, float] | None, stop_begin: float,
                stopped: float) -> dict[str, float | None]:
    """Wall seconds of a run's start-up (until the first simulated step seen), stepping and
    shutdown (stopping the processes): where a slow run spent its time."""
    return {
        'startup': round(first_seen[0] - start, 3) if first_seen else None,
        'stepping': (round(last_seen[0] - first_seen[0], 3) if first_seen and last_seen
                     else None),
        'shutdown': round(stopped - stop_begin, 3),
    }
