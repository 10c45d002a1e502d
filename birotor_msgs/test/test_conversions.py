"""birotor_msgs_py.conversions: the message path and the CDR-bytes path agree exactly.

The bytes are compared through rclpy's own deserializer (rclpy leaves CDR padding bytes
uninitialized, so two serializations of one message need not be equal byte for byte).
"""

import math

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Float64MultiArray

from birotor_msgs_py.conversions import (
    clock_cdr,
    clock_stamp_ns,
    flight_mode_cdr,
    flight_mode_message,
    flight_mode_sample,
    odometry_cdr,
    odometry_message,
    odometry_sample,
    odometry_stamp_ns,
    rotor_speed_cdr,
    rotor_speed_message,
    rotor_speeds,
    setpoint_cdr,
    setpoint_message,
    setpoint_sample,
)
from birotor_msgs_py.samples import FlightModeSample, InvalidMessageError, OdometrySample

RNG = np.random.default_rng(20261213)


def random_odometry_args(with_variances: bool) -> tuple:
    q = RNG.normal(size=4)
    q /= np.linalg.norm(q)
    args = (int(RNG.integers(0, 10**12)), RNG.normal(size=3) * 10, RNG.normal(size=3),
            q, RNG.normal(size=3) * 7)
    if with_variances:
        args += (RNG.uniform(0, 1, 6), RNG.uniform(0, 1, 6))
    return args


@pytest.mark.parametrize('with_variances', [False, True])
def test_odometry_message_has_every_field_of_the_inputs(with_variances):
    """What rclpy reads from odometry_cdr: frames, stamp, pose, body twist, covariances."""
    for _ in range(50):
        args = random_odometry_args(with_variances)
        stamp_ns, position, velocity, q, angular = args[:5]
        message = odometry_message(*args)
        assert (message.header.frame_id, message.child_frame_id) == ('odom', 'base_link')
        assert message.header.stamp.sec * 10**9 + message.header.stamp.nanosec == stamp_ns
        pose, twist = message.pose.pose, message.twist.twist
        assert [pose.position.x, pose.position.y, pose.position.z] == list(position)
        o = pose.orientation
        assert [o.w, o.x, o.y, o.z] == list(q)
        w, x, y, z = q  # the odom velocity, rotated into base_link (R^T v)
        rotation = np.array([
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
        np.testing.assert_allclose([twist.linear.x, twist.linear.y, twist.linear.z],
                                   rotation.T @ velocity, atol=1e-12)
        assert [twist.angular.x, twist.angular.y, twist.angular.z] == list(angular)
        for covariance, variances in ((message.pose.covariance, args[5:6]),
                                      (message.twist.covariance, args[6:7])):
            expected = np.diag(variances[0]) if variances else np.zeros((6, 6))
            np.testing.assert_array_equal(np.reshape(covariance, (6, 6)), expected)


def test_odometry_sample_same_from_message_and_bytes():
    for _ in range(50):
        args = random_odometry_args(True)
        message = odometry_message(*args)
        data = odometry_cdr(*args)
        typed, raw = odometry_sample(message), odometry_sample(data)
        for field in ('position_m', 'velocity_mps', 'orientation_wxyz',
                      'angular_velocity_rad_s'):
            assert np.array_equal(getattr(typed, field), getattr(raw, field)), field
        assert typed.stamp_ns == raw.stamp_ns == args[0]
        assert odometry_stamp_ns(message) == odometry_stamp_ns(data) == args[0]
        np.testing.assert_array_equal(raw.position_m, args[1])
        np.testing.assert_allclose(raw.velocity_mps, args[2], atol=1e-12)  # odom -> body -> odom
        np.testing.assert_allclose(raw.orientation_wxyz, args[3], atol=1e-15)


def test_odometry_sample_holds_float_tuples_and_checks_its_shape():
    sample = OdometrySample(np.int64(5), [0, 0, 1], np.array([3.0, 4.0, 0.0]), [1, 0, 0, 0],
                            (0.0, 0.0, 2.0))
    assert type(sample.stamp_ns) is int and sample.time_s == pytest.approx(5e-9)
    assert sample.position_m == (0.0, 0.0, 1.0) and type(sample.velocity_mps) is tuple
    assert sample.speed_mps() == 5.0 and sample.is_finite()
    assert not OdometrySample(0, (0, 0, 1), (0, 0, 0), (1, 0, 0, 0), (0, math.nan, 0)).is_finite()
    with pytest.raises(ValueError, match='position_m'):
        OdometrySample(0, (0.0, 0.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match='orientation_wxyz'):
        OdometrySample(0, (0, 0, 1), (0, 0, 0), (1, 0, 0), (0, 0, 0))
    with pytest.raises(ValueError, match='angular_velocity_rad_s'):
        OdometrySample(0, (0, 0, 1), (0, 0, 0), (1, 0, 0, 0), 'abc')
    with pytest.raises(ValueError, match='stamp_ns'):
        OdometrySample(0.5, (0, 0, 1), (0, 0, 0), (1, 0, 0, 0), (0, 0, 0))


@pytest.mark.parametrize('path', ['message', 'bytes'])
@pytest.mark.parametrize('bad, expected', [
    ({'position': (0.0, math.nan, 1.0)}, 'non-finite'),
    ({'angular': (math.inf, 0.0, 0.0)}, 'non-finite'),
    ({'orientation': (0.9, 0.0, 0.0, 0.0)}, 'not a unit quaternion'),
])
def test_odometry_garbage_is_refused(path, bad, expected):
    args = dict(stamp_ns=5, position=(0.0, 0.0, 1.0), velocity=(0.0, 0.0, 0.0),
                orientation=(1.0, 0.0, 0.0, 0.0), angular=(0.0, 0.0, 0.0)) | bad
    make = odometry_message if path == 'message' else odometry_cdr
    with pytest.raises(InvalidMessageError, match=expected) as refused:
        odometry_sample(make(*args.values()))
    assert refused.value.stamp_ns == 5  # readable: the node can still step on its stamp


def test_odometry_bytes_that_are_not_odometry_are_refused():
    data = odometry_cdr(*random_odometry_args(False))
    for cut in (0, 3, 11, 100, len(data) - 8):
        with pytest.raises(InvalidMessageError, match='odometry') as refused:
            odometry_sample(data[:cut])
        assert refused.value.stamp_ns is None  # not an odometry: no stamp to act on
    for garbage in (b'\x00\x00\x00\x00' + data[4:], data[:8], data[:40],
                    b'\x00\x01\x00\x00 not an odometry'):
        with pytest.raises(InvalidMessageError, match='odometry'):
            odometry_stamp_ns(garbage)


def setpoint_args() -> tuple:
    return (int(RNG.integers(0, 10**12)), *(RNG.normal(size=3) for _ in range(5)),
            float(RNG.normal()), int(RNG.integers(0, 3)), int(RNG.integers(0, 2**32)))


def test_setpoint_cdr_and_sample_agree():
    for _ in range(50):
        args = setpoint_args()
        message = setpoint_message(*args)
        data = setpoint_cdr(*args)
        assert message.header.frame_id == 'odom'
        assert [message.velocity.x, message.velocity.y, message.velocity.z] == list(args[2])
        typed, raw = setpoint_sample(message), setpoint_sample(data)
        assert typed.stamp_ns == raw.stamp_ns == args[0]
        for field, value in zip(('position_m', 'velocity_mps', 'acceleration_mps2',
                                 'jerk_mps3', 'snap_mps4'), args[1:6], strict=True):
            assert np.array_equal(getattr(typed, field), getattr(raw, field))
            np.testing.assert_array_equal(getattr(raw, field), value)
        assert (raw.yaw_rad, raw.phase, raw.plan_id) == (typed.yaw_rad, typed.phase,
                                                         typed.plan_id) == args[6:]


@pytest.mark.parametrize('path', ['message', 'bytes'])
def test_setpoint_garbage_is_refused(path):
    def convert(message):
        return message if path == 'message' else serialize_message(message)

    message = setpoint_message(*setpoint_args())
    message.header.frame_id = 'map'
    with pytest.raises(InvalidMessageError, match="frame 'map'"):
        setpoint_sample(convert(message))
    message = setpoint_message(*setpoint_args())
    message.jerk.y = math.nan
    with pytest.raises(InvalidMessageError, match='non-finite'):
        setpoint_sample(convert(message))
    message = setpoint_message(*setpoint_args())
    message.yaw = math.inf
    with pytest.raises(InvalidMessageError, match='yaw'):
        setpoint_sample(convert(message))


def test_rotor_speeds_from_values_message_and_bytes():
    speeds = [400.0, 0.0, 512.5, 0.0]
    message = rotor_speed_message(speeds)
    assert list(message.data) == speeds and message.layout.data_offset == 0
    assert [(d.label, d.size, d.stride) for d in message.layout.dim] == [('motor_1_to_4', 4, 4)]
    for values in (speeds, rotor_speed_message(speeds), rotor_speed_cdr(speeds)):
        np.testing.assert_array_equal(rotor_speeds(values), speeds)
    three = serialize_message(Float64MultiArray(data=[1.0, 2.0, 3.0]))
    with pytest.raises(InvalidMessageError, match='need 4 values'):
        rotor_speeds(three)
    with pytest.raises(InvalidMessageError, match='not finite'):
        rotor_speeds(rotor_speed_cdr([400.0, math.nan, 400.0, 400.0]))
    with pytest.raises(InvalidMessageError, match='rotor speeds'):
        rotor_speeds(rotor_speed_cdr(speeds)[:-9])


@pytest.mark.parametrize('transition_ns', [None, 0, 12_340_000_000])
def test_flight_mode_cdr_and_sample_agree(transition_ns):
    for detail in ('', 'x', 'motor 2 failed at t = 3.000 s'):
        args = (int(RNG.integers(0, 10**12)), 2, 2, (False, True, False, True), 1, detail,
                transition_ns)
        message = flight_mode_message(*args)
        data = flight_mode_cdr(*args)
        assert (message.reason, message.detail, message.header.frame_id) == (1, detail, '')
        assert flight_mode_sample(message) == flight_mode_sample(data) == FlightModeSample(
            args[0], 2, 2, (False, True, False, True))
        expected = transition_ns or 0
        assert (message.transition_stamp.sec * 10**9 + message.transition_stamp.nanosec
                == expected)


def test_flight_mode_bytes_that_are_not_one_are_refused():
    data = flight_mode_cdr(0, 0, 0, (False,) * 4, 0, 'startup', None)
    with pytest.raises(InvalidMessageError, match='flight mode'):
        flight_mode_sample(data[:20])


def test_clock_cdr_is_the_clock_message():
    from builtin_interfaces.msg import Time
    from rosgraph_msgs.msg import Clock

    for stamp_ns in (0, 10_000_000, 12_345_678_901):
        assert deserialize_message(clock_cdr(stamp_ns), Clock) == Clock(
            clock=Time(sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9))


def test_clock_stamp_ns_reads_clock_bytes_and_refuses_garbage():
    for stamp_ns in (0, 1, 1_999_999_999, 12_345_678_901_234):
        assert clock_stamp_ns(clock_cdr(stamp_ns)) == stamp_ns
    with pytest.raises(InvalidMessageError, match='clock'):
        clock_stamp_ns(b'\x00\x01\x00\x00\x01')
