"""The mode manager node's heartbeat schedule, without ROS (the node and the engine run it).

Once per control period, driven by the measured odometry of step k (time t_k), the mode
manager steps `ModeManager` at t_k + n T (n = lookahead periods) and publishes the status as
the FlightMode heartbeat stamped t_k + n T: the mode that applies from step k + n. On the
first odometry it steps every stamp from t_k to t_k + n T (with that odometry), so that the
first n steps have their heartbeat too. Stamps an odometry skipped over (the odometry they
were owed on never came) are stepped without odometry, as lost samples; a stamp at or before
the last heartbeat's is not stepped again (out of date).
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from birotor_control.mode_manager import ModeManager, ModeStatus, RotorCommandSample
from birotor_msgs_py.samples import OdometrySample
from birotor_node_kit.stamps import NS_PER_S


@dataclass(frozen=True)
class Heartbeat:
    """One FlightMode heartbeat: its stamp [ns], the status, and the stamp of the status's
    last transition [ns] (None when it has none)."""

    stamp_ns: int
    status: ModeStatus
    transition_ns: int | None


class HeartbeatSchedule:
    """Steps a ModeManager on the graph's heartbeat stamps (see the module docstring)."""

    def __init__(self, core: ModeManager, control_period_s: float,
                 lookahead_periods: int) -> None:
        self.core = core
        self._period_ns = round(control_period_s * 1e9)
        self._lookahead = lookahead_periods
        self.last_stamp_ns: int | None = None
        self.first_stamp_ns: int | None = None  # of the first odometry stepped on
        self.skipped_heartbeats = 0  # heartbeats stepped without their odometry
        self._contact_ns: int | None = None  # a ground contact not yet stepped on
        self._touchdown_reported = False  # ground contact for the next step

    def report_touchdown(self, stamp_ns: int) -> bool:
        """Take a ground contact stamped stamp_ns [ns]; False if refused.

        The contact is stepped once, with the first odometry stamped at or after it: an
        odometry of an earlier period (still waiting for its command) must not see it, and
        a contact the core did not count as a landing (a vehicle not yet airborne) must not
        land the vehicle later in flight. The touchdown topic is latched: a mode manager
        started after the vehicle touched the ground (by hand, in real time) gets that old
        contact at once; a contact from before the first odometry this schedule stepped on
        tells nothing of the flight it supervises, so it is refused.
        """
        if self.first_stamp_ns is None or stamp_ns < self.first_stamp_ns:
            return False
        if self._contact_ns is None or stamp_ns < self._contact_ns:
            self._contact_ns = stamp_ns
        return True

    def _take_contact(self, now_ns: int) -> None:
        """A contact stamped at or before now_ns [ns] goes to the next step, once."""
        if self._contact_ns is not None and now_ns >= self._contact_ns:
            self._touchdown_reported = True
            self._contact_ns = None

    @property
    def lookahead_ns(self) -> int:
        """The lookahead, ns: a heartbeat is stamped this far after its odometry."""
        return self._lookahead * self._period_ns

    def on_odometry(self, stamp_ns: int, odometry: OdometrySample | None,
                    command: RotorCommandSample | None = None
                    ) -> tuple[list[Heartbeat], int]:
        """The heartbeats owed on the odometry stamped stamp_ns (odometry None: unreadable but
        stamped) and how many of them were stepped without their odometry. command: the
        rotor speeds of the previous odometry's step, for the failure detector."""
        self._take_contact(stamp_ns)
        target_ns = stamp_ns + self.lookahead_ns
        if self.last_stamp_ns is None:  # the first odometry: heartbeats from its stamp on
            self.first_stamp_ns = stamp_ns
            return [b for ahead in range(self._lookahead + 1)
                    if (b := self.step(stamp_ns + ahead * self._period_ns, odometry,
                                       command))], 0
        beats = self.step_without_odometry(target_ns)
        skipped = len(beats)
        self.skipped_heartbeats += skipped
        beat = self.step(target_ns, odometry, command)
        return beats + ([beat] if beat else []), skipped

    def step_without_odometry(self, until_ns: int,
                              now_ns: int | None = None) -> list[Heartbeat]:
        """Step every stamp after the last heartbeat and before until_ns without odometry;
        now_ns: the clock, when it drives the steps (a contact up to it is taken)."""
        if self.last_stamp_ns is None:
            return []
        if now_ns is not None:
            self._take_contact(now_ns)
        owed = range(self.last_stamp_ns + self._period_ns, until_ns, self._period_ns)
        return [b for stamp_ns in owed if (b := self.step(stamp_ns, None))]

    def step(self, stamp_ns: int, odometry: OdometrySample | None,
             command: RotorCommandSample | None = None) -> Heartbeat | None:
        """Step the core at stamp_ns; None if the stamp is out of date."""
        if self.last_stamp_ns is not None and stamp_ns <= self.last_stamp_ns:
            return None
        status = self.core.step(stamp_ns * 1e-9, odometry, self._touchdown_reported, command)
        self._touchdown_reported = False  # 'since the last step' (ModeManager.step)
        self.last_stamp_ns = stamp_ns
        transition_ns = round(max(0.0, status.transition_time_s) * NS_PER_S) \
            if math.isfinite(status.transition_time_s) else None
        return Heartbeat(stamp_ns, status, transition_ns)


def invalid_odometry(stamp_ns: int) -> OdometrySample:
    """The sample of an odometry that was stamped but unreadable (non-finite values): the core
    sees it as invalid (FAILSAFE_INVALID_ODOMETRY) rather than missing."""
    nan = (math.nan,) * 3
    return OdometrySample(stamp_ns, nan, nan, (math.nan,) * 4, nan)
