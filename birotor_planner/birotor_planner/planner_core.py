"""The planner node's heartbeat logic, without ROS (the node and the in-process engine run it).

For every flight-mode heartbeat stamped s the planner gives the setpoint for s, sampled from
the one `ReferenceSchedule`. When the mode becomes EMERGENCY_LANDING the landing starts at s:
a case trajectory given up front (the paper's case studies), or a landing planned from the
measured odometry the mode manager decided the switch on, the sample stamped s - lookahead
(at s = 0, the latest one). Until that sample has come the heartbeats are queued, and their
setpoints follow the plan once it is made. Odometry is kept as received, by stamp (the last
50 periods), and read only when a plan needs it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from birotor_msgs_py.samples import OdometrySample
from birotor_planner.planner_parameters import PlannerSetup
from birotor_planner.schedule import PlanReport, ReferenceSchedule, ScheduledPoint

MODE_EMERGENCY_LANDING = 2  # birotor_msgs/FlightMode MODE_EMERGENCY_LANDING


@dataclass(frozen=True)
class LandingStarted:
    """A landing trajectory started at stamp_ns: a case trajectory (state and report None)
    or one planned from the odometry sample state (report says how)."""

    stamp_ns: int
    state: OdometrySample | None = None
    report: PlanReport | None = None


@dataclass
class PlannerReaction:
    """What an input asks of the planner: a landing started (publish its path first), then
    the setpoints of these stamps [ns], in order."""

    landing: LandingStarted | None = None
    setpoint_stamps_ns: list[int] = field(default_factory=list)


class PlannerCore:
    """The planner's schedule driven by heartbeats and odometry (see the module docstring)."""

    def __init__(self, setup: PlannerSetup,
                 read_odometry: Callable[[Any], OdometrySample | None] = lambda sample: sample
                 ) -> None:
        """read_odometry: the sample of a kept odometry, None for an unreadable one (the node
        keeps CDR bytes and reads them here; the engine keeps samples)."""
        self.setup = setup
        self.schedule = ReferenceSchedule(setup.mission, setup.limits, setup.landing_point_m)
        self._read = read_odometry
        self._mode: int | None = None
        self._pending_plan_stamp_ns: int | None = None
        self._queued_stamps_ns: list[int] = []
        self._odometry: dict[int, Any] = {}
        self.latest_odometry: Any = None

    @property
    def waiting_for_odometry(self) -> bool:
        """A landing waits for the odometry of its switch."""
        return self._pending_plan_stamp_ns is not None

    def add_odometry(self, stamp_ns: int, odometry: Any) -> PlannerReaction:
        """Keep an odometry (as received) by its stamp; a landing waiting for it is planned."""
        self.latest_odometry = odometry
        self._odometry[stamp_ns] = odometry
        oldest_ns = stamp_ns - 50 * self.setup.period_ns
        if next(iter(self._odometry)) < oldest_ns:
            for stamp in [s for s in self._odometry if s < oldest_ns]:
                del self._odometry[stamp]
        if self._pending_plan_stamp_ns is not None:
            return self._start_landing(self._pending_plan_stamp_ns)
        return PlannerReaction()

    def on_heartbeat(self, stamp_ns: int, mode: int) -> PlannerReaction:
        """The heartbeat stamped stamp_ns with its flight mode: the setpoint for it."""
        starts_landing = (mode == MODE_EMERGENCY_LANDING
                          and self._mode != MODE_EMERGENCY_LANDING)
        self._mode = mode
        if self._pending_plan_stamp_ns is not None:
            # Still waiting for the odometry of the switch: these setpoints follow the plan.
            self._queued_stamps_ns.append(stamp_ns)
            return PlannerReaction()
        if starts_landing:
            return self._start_landing(stamp_ns)
        return PlannerReaction(setpoint_stamps_ns=[stamp_ns])

    def setpoint(self, stamp_ns: int) -> ScheduledPoint:
        """The setpoint for the step stamped stamp_ns (odom)."""
        return self.schedule.sample(stamp_ns * 1e-9)

    def path(self) -> tuple[float, np.ndarray, np.ndarray]:
        """The active trajectory as a path: its start time [s], the times of path_samples
        poses from the start [s] and their positions (N, 3) in odom."""
        trajectory = self.schedule.trajectory
        times = np.linspace(0.0, max(trajectory.duration_s, 0.0), self.setup.path_samples)
        return self.schedule.start_time_s, times, trajectory.sample_many(times).position

    def _start_landing(self, stamp_ns: int) -> PlannerReaction:
        """Start the landing at the step stamped stamp_ns, or wait for its odometry."""
        setup = self.setup
        if setup.case is not None:
            self._pending_plan_stamp_ns = None
            self.schedule.use_landing_trajectory(setup.case, stamp_ns * 1e-9)
            return PlannerReaction(LandingStarted(stamp_ns), [stamp_ns])
        # Plan from the state the mode manager decided the switch on.
        state = self._read_kept(self._odometry.get(stamp_ns - setup.lookahead_ns))
        if state is None and stamp_ns == 0:
            state = self._read_kept(self.latest_odometry)
        if state is None:
            self._pending_plan_stamp_ns = stamp_ns
            return PlannerReaction()
        self._pending_plan_stamp_ns = None
        report = self.schedule.plan_landing(state.time_s, state.position_m, state.velocity_mps,
                                            duration_s=setup.landing_duration_s)
        stamps = [stamp_ns, *self._queued_stamps_ns]  # with the heartbeats that came meanwhile
        self._queued_stamps_ns.clear()
        return PlannerReaction(LandingStarted(stamp_ns, state, report), stamps)

    def _read_kept(self, odometry: Any) -> OdometrySample | None:
        return None if odometry is None else self._read(odometry)
