"""The samples the flight software reads from the graph's messages, without ROS.

birotor_msgs_py.conversions reads messages (or their CDR bytes) into these samples and writes
messages from plain values; the numbers that change on the way (the odometry's velocity is
published in base_link and read back in odom, its quaternion renormalised) are computed here,
in one place, so that code running the same cores without the middleware (the in-process
engine) gives the flight software exactly the numbers the graph gives it. Readers check that
every number is finite and raise InvalidMessageError otherwise, so a node never acts on
garbage.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math

import numpy as np

from birotor_node_kit.validation import is_integer

#: The frames of the graph's topics (REP 105; docs/conventions.md).
WORLD_FRAME = 'odom'
BODY_FRAME = 'base_link'


class InvalidMessageError(ValueError):
    """A message with a non-finite number, a wrong length or a wrong frame.

    ``stamp_ns``: the message's header stamp when it could be read (a message with bad
    values), None when not (bytes that are not the message): a node can then still act on
    the stamp (a step marked invalid) without reading the message twice.
    """

    def __init__(self, text: str, stamp_ns: int | None = None) -> None:
        super().__init__(text)
        self.stamp_ns = stamp_ns


@dataclass(frozen=True)
class OdometrySample:
    """A vehicle state as nav_msgs/Odometry carries it, the velocity converted to odom.

    stamp_ns: header stamp; position_m, velocity_mps: (3,) in odom (z up); orientation_wxyz:
    base_link -> odom; angular_velocity_rad_s: (3,) in base_link (FLU). The one sample every
    core reads (mode manager, failure detector, planner, controller): the velocity is in odom
    because the speed is frame-independent but the jump check is not (the birotor spins about
    z at tens of rad/s and a body-frame velocity turns with it).

    Vectors are tuples of floats (a sequence given is converted). The readers of this module
    refuse non-finite numbers; a sample built by hand may hold them (the mode manager's
    stand-in for a stamped but unreadable odometry does), and :meth:`is_finite` tells.
    """

    stamp_ns: int
    position_m: tuple[float, float, float]
    velocity_mps: tuple[float, float, float]
    orientation_wxyz: tuple[float, float, float, float]
    angular_velocity_rad_s: tuple[float, float, float]

    def __post_init__(self) -> None:
        if type(self.stamp_ns) is not int:
            if not is_integer(self.stamp_ns):
                raise ValueError(f'stamp_ns must be an integer (ns), got {self.stamp_ns!r}')
            object.__setattr__(self, 'stamp_ns', int(self.stamp_ns))
        for name, size in _ODOMETRY_VECTORS:
            value = getattr(self, name)
            if type(value) is not tuple:
                value = _float_tuple(name, value, size)
                object.__setattr__(self, name, value)
            if len(value) != size:
                raise ValueError(f'{name} must have {size} numbers, got {len(value)}')

    @property
    def time_s(self) -> float:
        """The stamp in seconds."""
        return self.stamp_ns * 1e-9

    def is_finite(self) -> bool:
        """True if every number of the sample is finite."""
        return all(map(math.isfinite, (*self.position_m, *self.velocity_mps,
                                       *self.orientation_wxyz, *self.angular_velocity_rad_s)))

    def speed_mps(self) -> float:
        """Norm of the velocity, m/s."""
        vx, vy, vz = self.velocity_mps
        return math.sqrt(vx * vx + vy * vy + vz * vz)


_ODOMETRY_VECTORS = (('position_m', 3), ('velocity_mps', 3), ('orientation_wxyz', 4),
                     ('angular_velocity_rad_s', 3))


def _float_tuple(name: str, value: Sequence[float], size: int) -> tuple[float, ...]:
    try:
        return tuple(map(float, value))
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be a sequence of {size} numbers, got {value!r}') from None


@dataclass(frozen=True)
class SetpointSample:
    """A trajectory sample from birotor_msgs/TrajectorySetpoint (odom): the vectors as tuples
    of floats, like OdometrySample's."""

    stamp_ns: int
    position_m: tuple[float, float, float]
    velocity_mps: tuple[float, float, float]
    acceleration_mps2: tuple[float, float, float]
    jerk_mps3: tuple[float, float, float]
    snap_mps4: tuple[float, float, float]
    yaw_rad: float
    phase: int
    plan_id: int


def _require_finite(name: str, values: Sequence[float], stamp_ns: int | None = None) -> None:
    """math.isfinite per value: a tenth of np.all(np.isfinite()) on these short vectors."""
    if not all(map(math.isfinite, values)):
        raise InvalidMessageError(f'{name} has a non-finite value: {list(values)}', stamp_ns)


@dataclass(frozen=True)
class FlightModeSample:
    """What the flight software reads from a FlightMode heartbeat (birotor_msgs/FlightMode)."""

    stamp_ns: int
    mode: int
    failed_motor: int  # 1..4, or FlightMode.MOTOR_NONE
    motors_off: tuple[bool, bool, bool, bool]  # index i = motor i + 1


def _rotate(q: Sequence[float], v: Sequence[float], transpose: bool) -> tuple[float, ...]:
    """R(q) v, or R(q)^T v, for a unit quaternion (w, x, y, z), in float arithmetic (a few
    times cheaper than numpy's on 3-vectors)."""
    w, x, y, z = q
    r00, r01, r02 = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
    r10, r11, r12 = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
    r20, r21, r22 = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
    a, b, c = v
    if transpose:
        return (r00 * a + r10 * b + r20 * c, r01 * a + r11 * b + r21 * c,
                r02 * a + r12 * b + r22 * c)
    return r00 * a + r01 * b + r02 * c, r10 * a + r11 * b + r12 * c, r20 * a + r21 * b + r22 * c


def _floats(values: Sequence[float]) -> list[float]:
    return [float(v) for v in (values.tolist() if isinstance(values, np.ndarray) else values)]


def odometry_body_velocity(orientation_wxyz: Sequence[float],
                           velocity_mps: Sequence[float]) -> tuple[float, float, float]:
    """The twist's linear velocity in base_link of a velocity in odom (what Odometry carries).

    orientation_wxyz: base_link -> odom; velocity_mps: (3,) in odom; returns floats in FLU.
    """
    return _rotate(_floats(orientation_wxyz), _floats(velocity_mps), transpose=True)


def odometry_sample_from_fields(stamp_ns: int, position: Sequence[float],
                                orientation_wxyz: Sequence[float],
                                body_velocity: Sequence[float],
                                angular_velocity: Sequence[float]) -> OdometrySample:
    """The sample of nav_msgs/Odometry's numbers: the quaternion renormalised, the velocity
    rotated into odom (REP 105: the twist is in base_link).

    Raises InvalidMessageError (stamp_ns set) for a non-finite number or a quaternion far
    from unit norm.
    """
    position, q = _floats(position), _floats(orientation_wxyz)
    body_velocity, angular_velocity = _floats(body_velocity), _floats(angular_velocity)
    _require_finite('odometry', (*position, *q, *body_velocity, *angular_velocity), stamp_ns)
    w, x, y, z = q
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    if abs(norm - 1.0) > 1e-3:
        raise InvalidMessageError(
            f'odometry orientation is not a unit quaternion (|q| = {norm})', stamp_ns)
    q = [w / norm, x / norm, y / norm, z / norm]
    return OdometrySample(stamp_ns, tuple(position), _rotate(q, body_velocity, transpose=False),
                          tuple(q), tuple(angular_velocity))


def setpoint_sample_from_fields(stamp_ns: int, frame_id: str,
                                vectors: Sequence[Sequence[float]], yaw_rad: float, phase: int,
                                plan_id: int) -> SetpointSample:
    """The sample of birotor_msgs/TrajectorySetpoint's numbers: vectors are position,
    velocity, acceleration, jerk, snap (odom); InvalidMessageError on a wrong frame or a
    non-finite number."""
    if frame_id not in ('', WORLD_FRAME):
        raise InvalidMessageError(f"setpoint frame '{frame_id}' is not '{WORLD_FRAME}'")
    position, velocity, acceleration, jerk, snap = (_floats(v) for v in vectors)
    _require_finite('setpoint', (*position, *velocity, *acceleration, *jerk, *snap))
    if not math.isfinite(yaw_rad):
        raise InvalidMessageError('setpoint yaw is not finite')
    return SetpointSample(stamp_ns, tuple(position), tuple(velocity), tuple(acceleration),
                          tuple(jerk), tuple(snap), yaw_rad=float(yaw_rad), phase=int(phase),
                          plan_id=int(plan_id))
