"""Conversions between ROS time messages and seconds, exact on the nanosecond grid.

The arithmetic needs no ROS: builtin_interfaces is imported only where a Time message is
built, so that ROS-free code (the cores, the in-process engine) can use the rest.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from builtin_interfaces.msg import Time

NS_PER_S = 1_000_000_000


def join_nanoseconds(sec: int, nanosec: int) -> int:
    """Nanoseconds of the (sec, nanosec) of a builtin_interfaces/Time."""
    return sec * NS_PER_S + nanosec


def split_nanoseconds(nanoseconds: int) -> tuple[int, int]:
    """(sec, nanosec) of a builtin_interfaces/Time for a nanosecond count (>= 0)."""
    sec, nanosec = divmod(int(nanoseconds), NS_PER_S)
    return sec, nanosec


def to_nanoseconds(stamp: Time) -> int:
    """Nanoseconds of a builtin_interfaces/Time."""
    return join_nanoseconds(stamp.sec, stamp.nanosec)


def from_nanoseconds(nanoseconds: int) -> Time:
    """builtin_interfaces/Time of a nanosecond count (>= 0)."""
    from builtin_interfaces.msg import Time
    sec, nanosec = split_nanoseconds(nanoseconds)
    return Time(sec=sec, nanosec=nanosec)


def from_seconds(seconds: float) -> Time:
    """builtin_interfaces/Time of seconds, rounded to the nearest nanosecond."""
    return from_nanoseconds(round(seconds * NS_PER_S))


def stamp_problem(stamp_ns: int, clock_ns: int, max_lead_ns: int, max_lag_ns: int,
                  what: str = 'stamp') -> str | None:
    """None if a received stamp is plausible against the receiving node's clock, else why not.

    Every stamp a node steps on (odometry, the flight-mode heartbeat, setpoints) must lie in
    [clock - max_lag, clock + max_lead] (all in ns of the graph's time, sim time in
    simulation). One message stamped far ahead would otherwise carry the node's notion of
    time with it (a mode manager that steps every heartbeat up to it, a controller whose
    tables are pruned to it), and every later, real message would then be dropped as old.
    The graph's own traffic leads the clock by design: the simulator publishes each state
    just before its /clock tick, and heartbeats and setpoints are stamped a few periods ahead.
    A clock at 0 is a node that has no /clock tick yet (a sim-time clock reads 0 until the
    first one; a node started by hand after the simulator gets its first state before its
    first tick): there is nothing to compare with then, and only a negative stamp is refused.
    `what` names the stamp in the answer, e.g. 'odometry'.
    """
    if clock_ns == 0 and stamp_ns >= 0:
        return None
    lead_ns = stamp_ns - clock_ns
    if lead_ns > max_lead_ns:
        return (f'{what} stamped t = {stamp_ns * 1e-9:.3f} s is {lead_ns * 1e-9:.3f} s ahead of '
                f"this node's clock (t = {clock_ns * 1e-9:.3f} s; at most "
                f'{max_lead_ns * 1e-9:g} s ahead is plausible)')
    if -lead_ns > max_lag_ns:
        return (f'{what} stamped t = {stamp_ns * 1e-9:.3f} s is {-lead_ns * 1e-9:.3f} s behind '
                f"this node's clock (t = {clock_ns * 1e-9:.3f} s; at most "
                f'{max_lag_ns * 1e-9:g} s behind is plausible)')
    return None
