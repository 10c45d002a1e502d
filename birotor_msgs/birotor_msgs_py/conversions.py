"""Conversions between the graph's messages and plain arrays (REP 103 frames, SI units).

One place for every node: the simulator writes Odometry from its state, the flight software
and the planner read it back, the planner writes TrajectorySetpoint and the controller reads
it. Readers check that every number is finite and raise InvalidMessageError otherwise, so a
node never acts on garbage.

Readers take the message or its CDR bytes (a raw subscription). Writers build the CDR bytes
(``*_cdr``, what the nodes publish); each ``*_message`` is those bytes read back by rclpy, so
a message is built in one place only. Why bytes: rclpy's conversion between message objects
and CDR costs 20-40 us per message on this machine, and the lock-step graph moves some twenty
per control step (docs/performance.md); birotor_node_kit.wire does it with ``struct`` in a few
microseconds. Tests check that the message path and the bytes path give the same samples.
"""

from __future__ import annotations

from collections.abc import Sequence
import math
from typing import Protocol

from nav_msgs.msg import Odometry
import numpy as np
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray

from birotor_msgs.msg import (
    ControllerState,
    FailureDetectorState,
    FlightMode,
    TrajectorySetpoint,
)
from birotor_msgs_py.samples import (
    BODY_FRAME,
    WORLD_FRAME,
    FlightModeSample,
    InvalidMessageError,
    OdometrySample,
    SetpointSample,
    odometry_body_velocity,
    odometry_sample_from_fields,
    setpoint_sample_from_fields,
)
from birotor_node_kit.stamps import join_nanoseconds, split_nanoseconds, to_nanoseconds
from birotor_node_kit.wire import Codec, WireError


def _decode(codec: Codec, data: bytes, name: str) -> tuple:
    try:
        return codec.decode(data)
    except WireError as error:
        raise InvalidMessageError(f'{name}: {error}') from None


# ---- rosgraph_msgs/Clock ------------------------------------------------------------------
_CLOCK = Codec(Clock)


def clock_cdr(stamp_ns: int) -> bytes:
    """rosgraph_msgs/Clock of a time, serialized (CDR): the simulator's /clock every period."""
    return _CLOCK.encode(split_nanoseconds(stamp_ns))


def clock_stamp_ns(data: bytes) -> int:
    """The time of a rosgraph_msgs/Clock's CDR bytes [ns]; InvalidMessageError on garbage."""
    return join_nanoseconds(*_decode(_CLOCK, data, 'clock'))


# ---- nav_msgs/Odometry ------------------------------------------------------------------
_ODOMETRY = Codec(Odometry)
_OD_STAMP = _ODOMETRY.index('header.stamp.sec')
_OD_POSITION = _ODOMETRY.index('pose.pose.position.x')
_OD_ORIENTATION = _ODOMETRY.index('pose.pose.orientation.x')  # x, y, z, w on the wire
_OD_LINEAR = _ODOMETRY.index('twist.twist.linear.x')
_OD_ANGULAR = _ODOMETRY.index('twist.twist.angular.x')


def _covariance(variances: Sequence[float] | None) -> list[float]:
    covariance = [0.0] * 36
    if variances is not None:
        for i, variance in enumerate(variances):
            covariance[7 * i] = float(variance)
    return covariance


def _odometry_fields(stamp_ns: int, position_m: Sequence[float],
                     velocity_mps: Sequence[float], orientation_wxyz: Sequence[float],
                     angular_velocity_rad_s: Sequence[float],
                     pose_variances: Sequence[float] | None,
                     twist_variances: Sequence[float] | None) -> tuple:
    """The flat leaves of nav_msgs/Odometry, in wire order."""
    w, x, y, z = (float(c) for c in orientation_wxyz)
    body_velocity = odometry_body_velocity((w, x, y, z), velocity_mps)
    return (*split_nanoseconds(stamp_ns), WORLD_FRAME, BODY_FRAME,
            *(float(v) for v in position_m[:3]), x, y, z, w, *_covariance(pose_variances),
            *(float(v) for v in body_velocity), *(float(v) for v in angular_velocity_rad_s[:3]),
            *_covariance(twist_variances))


def odometry_cdr(stamp_ns: int, position_m: Sequence[float], velocity_mps: Sequence[float],
                 orientation_wxyz: Sequence[float], angular_velocity_rad_s: Sequence[float],
                 pose_variances: Sequence[float] | None = None,
                 twist_variances: Sequence[float] | None = None) -> bytes:
    """nav_msgs/Odometry, serialized (CDR): pose in odom, twist in base_link (REP 105).

    velocity_mps is in odom and is rotated into base_link here; the optional variances
    (x, y, z, roll, pitch, yaw) and (vx, vy, vz, wx, wy, wz) fill the covariance diagonals.
    """
    return _ODOMETRY.encode(_odometry_fields(
        stamp_ns, position_m, velocity_mps, orientation_wxyz, angular_velocity_rad_s,
        pose_variances, twist_variances))


def odometry_message(*args, **kwargs) -> Odometry:
    """The same arguments as odometry_cdr; its message as an Odometry object."""
    return deserialize_message(odometry_cdr(*args, **kwargs), Odometry)


def odometry_stamp_ns(message: Odometry | bytes) -> int:
    """The header stamp of an Odometry or of its CDR bytes.

    Bytes are decoded whole (2 us), so that bytes which are not an Odometry give no stamp
    (InvalidMessageError) rather than whatever their first eight bytes say.
    """
    if isinstance(message, Odometry):
        return to_nanoseconds(message.header.stamp)
    f = _decode(_ODOMETRY, message, 'odometry')
    return join_nanoseconds(f[_OD_STAMP], f[_OD_STAMP + 1])


def odometry_sample(message: Odometry | bytes) -> OdometrySample:
    """Read nav_msgs/Odometry, or its CDR bytes (a raw subscription), into an OdometrySample.

    Pose in odom, twist in base_link (REP 105); the velocity is rotated into odom. Raises
    InvalidMessageError for bytes that are not an Odometry (its stamp_ns None), a non-finite
    number or a quaternion far from unit norm (its stamp_ns the message's).
    """
    if isinstance(message, Odometry):
        pose = message.pose.pose
        o, twist = pose.orientation, message.twist.twist
        stamp_ns = to_nanoseconds(message.header.stamp)
        position = (pose.position.x, pose.position.y, pose.position.z)
        q = (o.w, o.x, o.y, o.z)
        body_velocity = (twist.linear.x, twist.linear.y, twist.linear.z)
        angular = (twist.angular.x, twist.angular.y, twist.angular.z)
    else:
        f = _decode(_ODOMETRY, message, 'odometry')
        stamp_ns = join_nanoseconds(f[_OD_STAMP], f[_OD_STAMP + 1])
        position = f[_OD_POSITION:_OD_POSITION + 3]
        x, y, z, w = f[_OD_ORIENTATION:_OD_ORIENTATION + 4]
        q = (w, x, y, z)
        body_velocity = f[_OD_LINEAR:_OD_LINEAR + 3]
        angular = f[_OD_ANGULAR:_OD_ANGULAR + 3]
    return odometry_sample_from_fields(stamp_ns, position, q, body_velocity, angular)


# ---- birotor_msgs/TrajectorySetpoint ------------------------------------------------------
_SETPOINT = Codec(TrajectorySetpoint)
_SP_STAMP = _SETPOINT.index('header.stamp.sec')
_SP_FRAME = _SETPOINT.index('header.frame_id')
_SP_VECTORS = tuple(_SETPOINT.index(f'{name}.x') for name in (
    'position', 'velocity', 'acceleration', 'jerk', 'snap'))
_SP_YAW = _SETPOINT.index('yaw')
_SP_PHASE = _SETPOINT.index('phase')
_SP_PLAN = _SETPOINT.index('plan_id')


def _setpoint_fields(stamp_ns: int, vectors: Sequence[Sequence[float]], yaw_rad: float,
                     phase: int, plan_id: int) -> tuple:
    return (*split_nanoseconds(stamp_ns), WORLD_FRAME,
            *(float(v[i]) for v in vectors for i in range(3)),
            float(yaw_rad), int(phase), int(plan_id))


def setpoint_cdr(stamp_ns: int, position_m: Sequence[float], velocity_mps: Sequence[float],
                 acceleration_mps2: Sequence[float], jerk_mps3: Sequence[float],
                 snap_mps4: Sequence[float], yaw_rad: float, phase: int, plan_id: int) -> bytes:
    """birotor_msgs/TrajectorySetpoint in odom, serialized (CDR)."""
    return _SETPOINT.encode(_setpoint_fields(
        stamp_ns, (position_m, velocity_mps, acceleration_mps2, jerk_mps3, snap_mps4), yaw_rad,
        phase, plan_id))


def setpoint_message(*args, **kwargs) -> TrajectorySetpoint:
    """The same arguments as setpoint_cdr; its message as a TrajectorySetpoint object."""
    return deserialize_message(setpoint_cdr(*args, **kwargs), TrajectorySetpoint)


def setpoint_sample(message: TrajectorySetpoint | bytes) -> SetpointSample:
    """Read birotor_msgs/TrajectorySetpoint or its CDR bytes; InvalidMessageError on garbage."""
    if isinstance(message, TrajectorySetpoint):
        stamp_ns = to_nanoseconds(message.header.stamp)
        frame_id = message.header.frame_id
        vectors = [(v.x, v.y, v.z) for v in (message.position, message.velocity,
                                             message.acceleration, message.jerk, message.snap)]
        yaw, phase, plan_id = message.yaw, message.phase, message.plan_id
    else:
        f = _decode(_SETPOINT, message, 'setpoint')
        stamp_ns = join_nanoseconds(f[_SP_STAMP], f[_SP_STAMP + 1])
        frame_id = f[_SP_FRAME]
        vectors = [f[i:i + 3] for i in _SP_VECTORS]
        yaw, phase, plan_id = f[_SP_YAW], f[_SP_PHASE], f[_SP_PLAN]
    return setpoint_sample_from_fields(stamp_ns, frame_id, vectors, yaw, phase, plan_id)


# ---- birotor_msgs/FlightMode (the mode manager's heartbeat) -------------------------------
_MODE = Codec(FlightMode)
_FM_STAMP = _MODE.index('header.stamp.sec')
_FM_MODE = _MODE.index('mode')
_FM_FAILED = _MODE.index('failed_motor')
_FM_OFF = _MODE.index('motors_off[0]')


def _flight_mode_fields(stamp_ns: int, mode: int, failed_motor: int,
                        motors_off: Sequence[bool], reason: int, detail: str,
                        transition_ns: int | None) -> tuple:
    return (*split_nanoseconds(stamp_ns), '', int(mode), int(failed_motor),
            *(bool(off) for off in motors_off), int(reason), str(detail),
            *(split_nanoseconds(transition_ns) if transition_ns is not None else (0, 0)))


def flight_mode_cdr(stamp_ns: int, mode: int, failed_motor: int, motors_off: Sequence[bool],
                    reason: int, detail: str, transition_ns: int | None) -> bytes:
    """birotor_msgs/FlightMode, serialized (CDR); transition_ns None leaves transition_stamp 0."""
    return _MODE.encode(_flight_mode_fields(stamp_ns, mode, failed_motor, motors_off, reason,
                                            detail, transition_ns))


def flight_mode_message(*args, **kwargs) -> FlightMode:
    """The same arguments as flight_mode_cdr; its message as a FlightMode object."""
    return deserialize_message(flight_mode_cdr(*args, **kwargs), FlightMode)


def flight_mode_sample(message: FlightMode | bytes) -> FlightModeSample:
    """Read a FlightMode or its CDR bytes; InvalidMessageError for bytes that are not one."""
    if isinstance(message, FlightMode):
        return FlightModeSample(to_nanoseconds(message.header.stamp), int(message.mode),
                                int(message.failed_motor),
                                tuple(bool(v) for v in message.motors_off))
    f = _decode(_MODE, message, 'flight mode')
    return FlightModeSample(join_nanoseconds(f[_FM_STAMP], f[_FM_STAMP + 1]), f[_FM_MODE],
                            f[_FM_FAILED], tuple(f[_FM_OFF:_FM_OFF + 4]))


# ---- std_msgs/Float64MultiArray rotor speeds ----------------------------------------------
_MULTIARRAY = Codec(Float64MultiArray)
_MA_DATA = _MULTIARRAY.index('data')
ROTOR_SPEEDS_LABEL = 'motor_1_to_4'


def rotor_speed_cdr(speeds_rad_s: Sequence[float]) -> bytes:
    """std_msgs/Float64MultiArray of 4 rotor speeds (rad/s, index i = motor i + 1), CDR."""
    return _MULTIARRAY.encode((((ROTOR_SPEEDS_LABEL, 4, 4),), 0,
                               tuple(float(v) for v in speeds_rad_s)))


def rotor_speed_message(speeds_rad_s: Sequence[float]) -> Float64MultiArray:
    """rotor_speed_cdr's message as a Float64MultiArray object."""
    return deserialize_message(rotor_speed_cdr(speeds_rad_s), Float64MultiArray)


def rotor_speeds(values: Sequence[float] | Float64MultiArray | bytes,
                 max_speed_rad_s: float | None = None) -> np.ndarray:
    """Validate a rotor-speed array (4 values, rad/s, motor 1..4) and return it.

    values: the speeds, a Float64MultiArray, or its CDR bytes (a raw subscription).
    Raises InvalidMessageError for a wrong length, a non-finite value, a negative speed, or
    (when max_speed_rad_s is given) a speed more than 1e-6 above it.
    """
    if isinstance(values, Float64MultiArray):
        values = values.data
    elif isinstance(values, (bytes, bytearray, memoryview)):
        values = _decode(_MULTIARRAY, values, 'rotor speeds')[_MA_DATA]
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


# ---- birotor_msgs/ControllerState: the command of a step (for the failure detector) ---------
_CONTROLLER_STATE = Codec(ControllerState)
_CS_STAMP = _CONTROLLER_STATE.index('header.stamp.sec')
_CS_SPEEDS = _CONTROLLER_STATE.index('rotor_speed_command[0]')


def controller_command_sample(message: ControllerState | bytes
                              ) -> tuple[int, tuple[float, float, float, float]]:
    """(stamp_ns, rotor_speed_command) of a ControllerState or its CDR bytes.

    The stamp is the step the command was computed for (held until the next step).
    InvalidMessageError for bytes that are not one or a non-finite or negative speed.
    """
    if isinstance(message, (bytes, bytearray, memoryview)):
        f = _decode(_CONTROLLER_STATE, message, 'controller state')
        stamp_ns = join_nanoseconds(f[_CS_STAMP], f[_CS_STAMP + 1])
        speeds = tuple(float(v) for v in f[_CS_SPEEDS:_CS_SPEEDS + 4])
    else:
        stamp_ns = to_nanoseconds(message.header.stamp)
        speeds = tuple(float(v) for v in message.rotor_speed_command)
    if len(speeds) != 4 or not all(math.isfinite(v) and v >= 0.0 for v in speeds):
        raise InvalidMessageError(f'controller state: rotor speeds not 4 finite values >= 0: '
                                  f'{speeds}', stamp_ns)
    return stamp_ns, speeds  # type: ignore[return-value]


# ---- birotor_msgs/FailureDetectorState ------------------------------------------------------
_DETECTOR_STATE = Codec(FailureDetectorState)


class DetectorStatusFields(Protocol):
    """What failure_detector_state_cdr reads of a detector status (failure_detector.py).

    Read-only members, so that a frozen dataclass matches.
    """

    @property
    def decision(self) -> int:
        """The decision (an int enum)."""

    @property
    def cause(self) -> int:
        """The cause of the decision (an int enum)."""

    @property
    def motor(self) -> int:
        """The motor of the latched decision (0: none)."""

    @property
    def effectiveness(self) -> float:
        """The effectiveness of the latched decision."""

    @property
    def decision_time_s(self) -> float:
        """The sample time of the latch (NaN before)."""

    @property
    def candidate_motor(self) -> int:
        """The motor flagged (0: none)."""

    @property
    def residual(self) -> Sequence[float]:
        """The one-period residual (4 values)."""

    @property
    def loss_estimate(self) -> Sequence[float]:
        """delta_j of every motor."""

    @property
    def loss_sigma(self) -> Sequence[float]:
        """sigma_j of every motor."""

    @property
    def score(self) -> Sequence[float]:
        """(delta_j - b_j) / sigma_j of every motor."""


def failure_detector_state_cdr(stamp_ns: int, status: DetectorStatusFields,
                               acting: bool) -> bytes:
    """birotor_msgs/FailureDetectorState of a detector status (failure_detector.py), CDR.

    stamp_ns: the odometry time the status was decided on; NaN arrays are written as NaN.
    """
    sec, nanosec = split_nanoseconds(stamp_ns)
    when = status.decision_time_s
    d_sec, d_nanosec = split_nanoseconds(round(when * 1e9)) if math.isfinite(when) else (0, 0)
    fields = {'header.stamp.sec': sec, 'header.stamp.nanosec': nanosec,
              'header.frame_id': BODY_FRAME, 'decision': int(status.decision),
              'cause': int(status.cause), 'acting': bool(acting), 'motor': int(status.motor),
              'effectiveness': float(status.effectiveness),
              'decision_stamp.sec': d_sec, 'decision_stamp.nanosec': d_nanosec,
              'candidate_motor': int(status.candidate_motor)}
    for name in ('residual', 'loss_estimate', 'loss_sigma', 'score'):
        for i, value in enumerate(getattr(status, name)):
            fields[f'{name}[{i}]'] = float(value)
    return _DETECTOR_STATE.encode([fields[name] for name in _DETECTOR_STATE.fields])
