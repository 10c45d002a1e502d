"""Conversions between the graph's messages and plain arrays (REP 103 frames, SI units).

One place for every node: the simulator writes Odometry from its state, the flight software
and the planner read it back, the planner writes TrajectorySetpoint and the controller reads
it. Readers check that every number is finite and raise InvalidMessageError otherwise, so a
node never acts on garbage.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math

from geometry_msgs.msg import Point, Quaternion, Vector3
from nav_msgs.msg import Odometry
import numpy as np
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from birotor_msgs.msg import TrajectorySetpoint
from birotor_msgs_py.stamps import from_nanoseconds, to_nanoseconds
from birotor_msgs_py.topics import BODY_FRAME, WORLD_FRAME


class InvalidMessageError(ValueError):
    """A message with a non-finite number, a wrong length or a wrong frame."""


@dataclass(frozen=True)
class OdometrySample:
    """A vehicle state from nav_msgs/Odometry: pose in odom, velocity converted to odom.

    stamp_ns: header stamp; position_m, velocity_mps (odom); orientation_wxyz (base_link ->
    odom); angular_velocity_rad_s (base_link, FLU).
    """

    stamp_ns: int
    position_m: np.ndarray
    velocity_mps: np.ndarray
    orientation_wxyz: np.ndarray
    angular_velocity_rad_s: np.ndarray

    @property
    def time_s(self) -> float:
        return self.stamp_ns * 1e-9


@dataclass(frozen=True)
class SetpointSample:
    """A trajectory sample from birotor_msgs/TrajectorySetpoint (odom)."""

    stamp_ns: int
    position_m: np.ndarray
    velocity_mps: np.ndarray
    acceleration_mps2: np.ndarray
    jerk_mps3: np.ndarray
    snap_mps4: np.ndarray
    yaw_rad: float
    phase: int
    plan_id: int


def rotation_matrix_wxyz(q: Sequence[float]) -> np.ndarray:
    """Rotation matrix of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def _vector(v: Vector3 | Point) -> np.ndarray:
    return np.array([v.x, v.y, v.z], dtype=float)


def _require_finite(name: str, *arrays: np.ndarray) -> None:
    for array in arrays:
        if not np.all(np.isfinite(array)):
            raise InvalidMessageError(f'{name} has a non-finite value: {array.tolist()}')


def odometry_message(stamp_ns: int, position_m: Sequence[float], velocity_mps: Sequence[float],
                     orientation_wxyz: Sequence[float], angular_velocity_rad_s: Sequence[float],
                     pose_variances: Sequence[float] | None = None,
                     twist_variances: Sequence[float] | None = None) -> Odometry:
    """nav_msgs/Odometry: pose in odom, twist in base_link (REP 105).

    velocity_mps is in odom and is rotated into base_link here; the optional variances
    (x, y, z, roll, pitch, yaw) and (vx, vy, vz, wx, wy, wz) fill the covariance diagonals.
    """
    message = Odometry()
    message.header.stamp = from_nanoseconds(stamp_ns)
    message.header.frame_id = WORLD_FRAME
    message.child_frame_id = BODY_FRAME
    pose = message.pose.pose
    pose.position = Point(x=float(position_m[0]), y=float(position_m[1]),
                          z=float(position_m[2]))
    w, x, y, z = (float(c) for c in orientation_wxyz)
    pose.orientation = Quaternion(x=x, y=y, z=z, w=w)
    body_velocity = rotation_matrix_wxyz((w, x, y, z)).T @ np.asarray(velocity_mps, dtype=float)
    message.twist.twist.linear = Vector3(x=float(body_velocity[0]), y=float(body_velocity[1]),
                                         z=float(body_velocity[2]))
    message.twist.twist.angular = Vector3(x=float(angular_velocity_rad_s[0]),
                                          y=float(angular_velocity_rad_s[1]),
                                          z=float(angular_velocity_rad_s[2]))
    if pose_variances is not None:
        covariance = [0.0] * 36
        for i, variance in enumerate(pose_variances):
            covariance[7 * i] = float(variance)
        message.pose.covariance = covariance
    if twist_variances is not None:
        covariance = [0.0] * 36
        for i, variance in enumerate(twist_variances):
            covariance[7 * i] = float(variance)
        message.twist.covariance = covariance
    return message


def odometry_sample(message: Odometry) -> OdometrySample:
    """Read nav_msgs/Odometry (pose in odom, twist in base_link) into an OdometrySample.

    Raises InvalidMessageError for a non-finite number or a quaternion far from unit norm.
    """
    pose = message.pose.pose
    q = np.array([pose.orientation.w, pose.orientation.x, pose.orientation.y,
                  pose.orientation.z])
    position = _vector(pose.position)
    body_velocity = _vector(message.twist.twist.linear)
    angular = _vector(message.twist.twist.angular)
    _require_finite('odometry', position, q, body_velocity, angular)
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > 1e-3:
        raise InvalidMessageError(f'odometry orientation is not a unit quaternion (|q| = {norm})')
    q = q / norm
    return OdometrySample(
        stamp_ns=to_nanoseconds(message.header.stamp), position_m=position,
        velocity_mps=rotation_matrix_wxyz(q) @ body_velocity, orientation_wxyz=q,
        angular_velocity_rad_s=angular)


def setpoint_message(stamp_ns: int, position_m: Sequence[float], velocity_mps: Sequence[float],
                     acceleration_mps2: Sequence[float], jerk_mps3: Sequence[float],
                     snap_mps4: Sequence[float], yaw_rad: float, phase: int,
                     plan_id: int) -> TrajectorySetpoint:
    """birotor_msgs/TrajectorySetpoint in odom."""
    message = TrajectorySetpoint()
    message.header.stamp = from_nanoseconds(stamp_ns)
    message.header.frame_id = WORLD_FRAME
    message.position = Point(x=float(position_m[0]), y=float(position_m[1]),
                             z=float(position_m[2]))
    for field, values in (('velocity', velocity_mps), ('acceleration', acceleration_mps2),
                          ('jerk', jerk_mps3), ('snap', snap_mps4)):
        setattr(message, field, Vector3(x=float(values[0]), y=float(values[1]),
                                        z=float(values[2])))
    message.yaw = float(yaw_rad)
    message.phase = int(phase)
    message.plan_id = int(plan_id)
    return message


def setpoint_sample(message: TrajectorySetpoint) -> SetpointSample:
    """Read birotor_msgs/TrajectorySetpoint; raises InvalidMessageError on garbage."""
    if message.header.frame_id not in ('', WORLD_FRAME):
        raise InvalidMessageError(
            f"setpoint frame '{message.header.frame_id}' is not '{WORLD_FRAME}'")
    arrays = [_vector(message.position), _vector(message.velocity),
              _vector(message.acceleration), _vector(message.jerk), _vector(message.snap)]
    _require_finite('setpoint', *arrays)
    if not math.isfinite(message.yaw):
        raise InvalidMessageError('setpoint yaw is not finite')
    return SetpointSample(to_nanoseconds(message.header.stamp), *arrays,
                          yaw_rad=float(message.yaw), phase=int(message.phase),
                          plan_id=int(message.plan_id))


def rotor_speed_message(speeds_rad_s: Sequence[float]) -> Float64MultiArray:
    """std_msgs/Float64MultiArray of 4 rotor speeds (rad/s), index i = motor i + 1."""
    message = Float64MultiArray()
    message.layout.dim = [MultiArrayDimension(label='motor_1_to_4', size=4, stride=4)]
    message.data = [float(v) for v in speeds_rad_s]
    return message


def rotor_speeds(values: Sequence[float], max_speed_rad_s: float | None = None) -> np.ndarray:
    """Validate a rotor-speed array (4 values, rad/s, motor 1..4) and return it.

    Raises InvalidMessageError for a wrong length, a non-finite value, a negative speed, or
    (when max_speed_rad_s is given) a speed more than 1e-6 above it.
    """
    speeds = np.asarray(values, dtype=float)
    if speeds.shape != (4,):
        raise InvalidMessageError(f'rotor speeds need 4 values (motor 1..4), got {speeds.size}')
    if not np.all(np.isfinite(speeds)):
        raise InvalidMessageError(f'rotor speeds not finite: {speeds.tolist()}')
    if np.any(speeds < 0.0):
        raise InvalidMessageError(f'negative rotor speed: {speeds.tolist()}')
    if max_speed_rad_s is not None and np.any(speeds > max_speed_rad_s + 1e-6):
        raise InvalidMessageError(
            f'rotor speed above the limit {max_speed_rad_s:g} rad/s: {speeds.tolist()}')
    return speeds
