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


def to_seconds(stamp: Time) -> float:
    """Seconds of a builtin_interfaces/Time."""
    return stamp.sec + stamp.nanosec * 1e-9


def from_nanoseconds(nanoseconds: int) -> Time:
    """builtin_interfaces/Time of a nanosecond count (>= 0)."""
    from builtin_interfaces.msg import Time
    sec, nanosec = split_nanoseconds(nanoseconds)
    return Time(sec=sec, nanosec=nanosec)


def from_seconds(seconds: float) -> Time:
    """builtin_interfaces/Time of seconds, rounded to the nearest nanosecond."""
    return from_nanoseconds(round(seconds * NS_PER_S))
