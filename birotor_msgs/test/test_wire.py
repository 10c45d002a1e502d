"""birotor_node_kit.wire: the CDR codec against rclpy's own serialization (no DDS needed).

encode must write what rclpy.serialization.serialize_message writes. rmw_fastrtps leaves its
alignment and end padding uninitialised (heap garbage), so "the same bytes" is checked as:
the same length, and wherever the two differ, a byte deserialize_message ignores (flipping
it gives the same message) that is zero in ours.

The test lives with the interfaces because its vectors include them (FlightMode,
TrajectorySetpoint, ...): birotor_node_kit knows no birotor message, and birotor_msgs_py
relies on the codec reading and writing exactly these.
"""

from __future__ import annotations

import importlib
import math
import random
import struct

from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import Odometry
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from rosidl_parser import definition as idl
from sensor_msgs.msg import JointState
from std_msgs.msg import Empty, Float64MultiArray, MultiArrayDimension, String, UInt8

from birotor_msgs.msg import (
    ControllerState,
    FlightMode,
    MotorFault,
    Touchdown,
    TrajectorySetpoint,
)
from birotor_node_kit.wire import CDR_LE_HEADER, Codec, WireError

TYPES = (Odometry, Float64MultiArray, Clock, TransformStamped, FlightMode, TrajectorySetpoint,
         ControllerState, MotorFault, Touchdown)
MESSAGES_PER_TYPE = 30
ASCII = 'abcdefghijklmnopqrstuvwxyz_/0123456789'
NON_ASCII = 'aé→ü_ß🚁'  # 1 to 4 UTF-8 bytes per character
SEQUENCE_LENGTHS = (0, 1, 5)
_INTS = {'int8': (8, True), 'uint8': (8, False), 'int16': (16, True), 'uint16': (16, False),
         'int32': (32, True), 'uint32': (32, False), 'int64': (64, True), 'uint64': (64, False)}


class Random:
    """Random field values; string lengths and sequence lengths cycle with the message index,
    so every alignment after a string (lengths 0..9) and sequences of 0, 1, 5 are covered."""

    def __init__(self, seed: int, sequence_lengths: tuple[int, ...] = SEQUENCE_LENGTHS) -> None:
        self.rng = random.Random(seed)
        self.text_length = seed % 10
        self.sequence_length = sequence_lengths[seed % len(sequence_lengths)]
        self.alphabet = NON_ASCII if seed % 4 == 3 else ASCII

    def message(self, message_type: type):
        message = message_type()
        for field, t in zip(message_type.get_fields_and_field_types(),
                            message_type.SLOT_TYPES, strict=True):
            setattr(message, field, self.value(t))
        return message

    def value(self, t):
        if isinstance(t, idl.BasicType):
            return self.basic(t.typename)
        if isinstance(t, idl.NamespacedType):
            return self.message(getattr(importlib.import_module('.'.join(t.namespaces)),
                                        t.name))
        if isinstance(t, idl.AbstractString):
            n = min(self.text_length, getattr(t, 'maximum_size', 99))
            return ''.join(self.rng.choice(self.alphabet) for _ in range(n))
        if isinstance(t, idl.Array):
            return [self.value(t.value_type) for _ in range(t.size)]
        n = min(self.sequence_length, getattr(t, 'maximum_size', 99))
        return [self.value(t.value_type) for _ in range(n)]

    def basic(self, typename: str):
        rng = self.rng
        if typename == 'boolean':
            return rng.random() < 0.5
        if typename == 'octet':
            return bytes([rng.randrange(256)])
        if typename == 'double':
            return rng.choice((rng.uniform(-1e6, 1e6), rng.gauss(0.0, 1.0), 0.0, -1e-300))
        if typename == 'float':  # exact in float32, so it survives the round trip
            return struct.unpack('<f', struct.pack('<f', rng.uniform(-1e3, 1e3)))[0]
        bits, signed = _INTS[typename]
        low = -(1 << (bits - 1)) if signed else 0
        return rng.choice((low, low + (1 << bits) - 1, rng.randrange(low, low + (1 << bits))))


def messages(message_type: type, count: int = MESSAGES_PER_TYPE,
             sequence_lengths: tuple[int, ...] = SEQUENCE_LENGTHS) -> list:
    return [Random(seed, sequence_lengths).message(message_type) for seed in range(count)]


def _reads_same(data: bytes, message) -> bool:
    try:
        return deserialize_message(data, type(message)) == message
    except Exception:  # noqa: BLE001 - any failure means the byte is read
        return False


def is_ignored(data: bytes, i: int, message) -> bool:
    """Whether deserialize_message ignores byte i of rclpy's CDR of message (padding).

    Two flips: rclpy reads a string length 0 as '' (like length 1) and any nonzero byte as
    True, so one flip can leave the message unchanged for a byte that is read.
    """
    flips = []
    for bit in (0x01, 0x80):
        changed = bytearray(data)
        changed[i] ^= bit
        flips.append(bytes(changed))
    return all(_reads_same(flip, message) for flip in flips)


def assert_same_wire(ours: bytes, theirs: bytes, message) -> None:
    """ours == serialize_message(message), up to rmw_fastrtps's uninitialised padding: where
    they differ, rclpy must ignore the byte and ours must be zero."""
    assert len(ours) == len(theirs)
    assert ours[:4] == theirs[:4] == CDR_LE_HEADER
    differ = [i for i in range(len(ours)) if ours[i] != theirs[i]]
    assert [i for i in differ if ours[i] or not is_ignored(theirs, i, message)] == []


@pytest.mark.parametrize('message_type', TYPES, ids=lambda t: t.__name__)
def test_random_messages_match_rclpy(message_type):
    codec = Codec(message_type)
    for message in messages(message_type):
        theirs = serialize_message(message)
        flat = codec.flatten(message)
        assert len(flat) == len(codec.fields)
        assert codec.decode(theirs) == flat
        ours = codec.encode(flat)
        assert_same_wire(ours, theirs, message)
        assert deserialize_message(ours, message_type) == message
        assert codec.decode(ours) == flat


def _all_message_types(packages: tuple[str, ...]) -> list[type]:
    found = []
    for package in packages:
        module = importlib.import_module(f'{package}.msg')
        found += [getattr(module, name) for name in sorted(dir(module))
                  if hasattr(getattr(module, name), 'SLOT_TYPES')]
    return found


@pytest.mark.parametrize('message_type', _all_message_types((
    'builtin_interfaces', 'std_msgs', 'geometry_msgs', 'nav_msgs', 'sensor_msgs',
    'rosgraph_msgs', 'diagnostic_msgs', 'visualization_msgs')), ids=lambda t: t.__name__)
def test_every_installed_type_matches_rclpy(message_type):
    """Generality: every type of these packages, default and random, padding rules included."""
    codec = Codec(message_type)
    for message in [message_type(), *messages(message_type, 4, (0, 1, 2))]:
        theirs = serialize_message(message)
        flat = codec.flatten(message)
        assert codec.decode(theirs) == flat
        assert_same_wire(codec.encode(flat), theirs, message)


def test_decode_types_and_values():
    message = FlightMode(mode=2, failed_motor=4, motors_off=[False, True, False, True],
                         reason=7, detail='motor 4 → off')
    message.header.frame_id = 'odom'
    message.transition_stamp.sec = -3
    values = Codec(FlightMode).decode(serialize_message(message))
    assert values == (0, 0, 'odom', 2, 4, False, True, False, True, 7, 'motor 4 → off', -3, 0)
    assert [type(v) for v in values[5:9]] == [bool] * 4
    multiarray = Float64MultiArray(data=[1.0, 2.5, -3.0, 4.0])
    multiarray.layout.dim = [MultiArrayDimension(label='motor_1_to_4', size=4, stride=4)]
    flat = Codec(Float64MultiArray).decode(serialize_message(multiarray))
    assert flat == ((('motor_1_to_4', 4, 4),), 0, (1.0, 2.5, -3.0, 4.0))


def test_non_finite_floats():
    message = Random(5).message(Odometry)
    message.pose.pose.position.x = math.nan
    message.pose.covariance[35] = math.inf
    message.twist.twist.angular.z = -math.inf
    codec = Codec(Odometry)
    theirs = serialize_message(message)
    values = codec.decode(theirs)
    assert math.isnan(values[codec.index('pose.pose.position.x')])
    assert values[codec.index('pose.covariance[35]')] == math.inf
    assert values[codec.index('twist.twist.angular.z')] == -math.inf
    ours = codec.encode(codec.flatten(message))
    assert codec.encode(values) == ours
    finite = Random(5).message(Odometry)  # the same layout without NaN, to find the padding
    finite_cdr = serialize_message(finite)
    differ = [i for i in range(len(ours)) if ours[i] != theirs[i]]
    assert len(ours) == len(theirs) == len(finite_cdr)
    assert [i for i in differ if ours[i] or not is_ignored(finite_cdr, i, finite)] == []


def test_odometry_fields():
    codec = Codec(Odometry)
    assert codec.fields[:4] == ('header.stamp.sec', 'header.stamp.nanosec', 'header.frame_id',
                                'child_frame_id')
    assert codec.index('pose.pose.position.x') == 4
    assert codec.index('pose.pose.orientation.w') == 10
    assert codec.index('pose.covariance[0]') == 11
    assert codec.index('pose.covariance[35]') == 46
    assert codec.index('twist.twist.linear.x') == 47
    assert codec.index('twist.covariance[35]') == 88
    assert len(codec.fields) == 89 and len(set(codec.fields)) == 89
    message = Random(1).message(Odometry)
    values = codec.decode(serialize_message(message))
    assert values[codec.index('pose.pose.orientation.w')] == message.pose.pose.orientation.w
    assert values[codec.index('twist.covariance[35]')] == message.twist.covariance[35]
    assert values[codec.index('child_frame_id')] == message.child_frame_id


def test_sequence_leaves_are_single_fields():
    assert Codec(Float64MultiArray).fields == ('layout.dim', 'layout.data_offset', 'data')
    assert Codec(JointState).fields[-4:] == ('name', 'position', 'velocity', 'effort')
    assert Codec(Empty).fields == ()


@pytest.mark.parametrize('name', ['pose.pose.orientation.q', 'pose.covariance[36]', 'poses',
                                  'header.stamp', ''])
def test_unknown_field_raises_key_error(name):
    with pytest.raises(KeyError) as error:
        Codec(Odometry).index(name)
    assert repr(name) in str(error.value)


def test_unknown_field_names_the_valid_ones():
    with pytest.raises(KeyError, match=r'pose\.pose\.orientation\.w'):
        Codec(Odometry).index('pose.pose.orientation.q')
    with pytest.raises(KeyError, match=r'header.*child_frame_id.*pose.*twist'):
        Codec(Odometry).index('poses')


@pytest.mark.parametrize('message_type', [Odometry, FlightMode, Float64MultiArray,
                                          TrajectorySetpoint, Clock], ids=lambda t: t.__name__)
def test_every_truncation_is_a_wire_error(message_type):
    codec = Codec(message_type)
    for message in messages(message_type, 4, (1, 5)):  # no empty float64[]: no end padding
        data = codec.encode(codec.flatten(message))
        for cut in range(len(data)):
            with pytest.raises(WireError):
                codec.decode(data[:cut])


def _flight_mode_bytes(detail: str = 'abc') -> bytes:
    message = FlightMode(detail=detail, motors_off=[True, False, False, True])
    message.header.frame_id = 'odom'
    return serialize_message(message)


# FlightMode offsets (absolute): frame_id length 12, 'odom' 16..19, NUL 20, mode 21,
# failed_motor 22, motors_off 23..26, reason 27, detail length 28, 'abc' 32..34, NUL 35.
@pytest.mark.parametrize(('offset', 'new', 'match'), [
    (0, b'\x00\x00\x00\x00', 'big-endian'),
    (0, b'\x00\x01\x00\x01', 'encapsulation header'),
    (1, b'\x03', 'encapsulation header'),
    (12, struct.pack('<I', 0xFFFFFFFF), 'frame_id: string length 4294967295 past the end'),
    (12, struct.pack('<I', 0), 'frame_id: string length 0'),
    (12, struct.pack('<I', 4), 'frame_id: string without its NUL'),
    (20, b'x', 'frame_id: string without its NUL'),
    (17, b'\xff', 'frame_id: string is not UTF-8'),
    (17, b'\x00', 'frame_id: string with a NUL'),
    (28, struct.pack('<I', 1 << 31), 'detail: string length'),
    (24, b'\x02', 'boolean byte is 2'),
])
def test_corrupt_flight_mode_is_a_wire_error(offset, new, match):
    data = bytearray(_flight_mode_bytes())
    assert Codec(FlightMode).decode(data)[2] == 'odom'
    data[offset:offset + len(new)] = new
    with pytest.raises(WireError, match=match):
        Codec(FlightMode).decode(bytes(data))


@pytest.mark.parametrize('payload', [b'\x00', b'\x00\x00', b'\x00\x00\x00',
                                     b'\x00\x00\x00\x00', b'\x07\x00\x00\x00'])
def test_a_payload_too_short_for_a_message_is_not_called_big_endian(payload):
    # DDS pads a 1- to 3-byte payload to 4 bytes, so a 1-byte b'\x00' arrives as 00 00 00 00:
    # a header-sized payload with no message, not a big-endian CDR header.
    with pytest.raises(WireError, match='too short for a CDR message') as error:
        Codec(FlightMode).decode(payload)
    assert 'big-endian' not in str(error.value)


def _multiarray_bytes() -> bytes:
    message = Float64MultiArray(data=[1.0, 2.0, 3.0, 4.0])
    message.layout.dim = [MultiArrayDimension(label='m', size=4, stride=4)]
    return serialize_message(message)


# Float64MultiArray offsets: dim count 4, label length 8, 'm' 12, NUL 13, size 16, stride 20,
# data_offset 24, data count 28, data 32..63.
@pytest.mark.parametrize(('offset', 'count', 'match'), [
    (4, 0xFFFFFFFF, 'layout.dim: 4294967295 elements cannot fit'),
    (4, 2, 'truncated|label'),
    (28, 0xFFFFFFFF, 'data: 4294967295 elements cannot fit'),
    (28, 5, 'data: 5 elements cannot fit in 32 bytes'),
    (8, 0x10000, 'label: string length 65536 past the end'),
])
def test_corrupt_sequence_is_a_wire_error(offset, count, match):
    data = bytearray(_multiarray_bytes())
    data[offset:offset + 4] = struct.pack('<I', count)
    with pytest.raises(WireError, match=match):
        Codec(Float64MultiArray).decode(bytes(data))


def test_random_corruption_never_raises_anything_but_wire_error():
    rng = random.Random(7)
    for message_type in (Odometry, FlightMode, Float64MultiArray, JointState):
        codec = Codec(message_type)
        for message in messages(message_type, 6):
            data = serialize_message(message)
            for _ in range(300):
                changed = bytearray(data)
                for _ in range(rng.randint(1, 4)):
                    changed[rng.randrange(len(changed))] = rng.randrange(256)
                try:
                    codec.decode(bytes(changed))
                except WireError:
                    pass


def test_decode_accepts_bytes_bytearray_memoryview():
    data = _flight_mode_bytes()
    codec = Codec(FlightMode)
    expected = codec.decode(data)
    assert codec.decode(bytearray(data)) == expected
    assert codec.decode(memoryview(data)) == expected
    assert codec.decode(memoryview(b'xx' + data)[2:]) == expected


def test_plain_types_are_padded_to_four_bytes_like_rclpy():
    """rmw_fastrtps pads a plain (fixed-layout) type to 4 bytes; a publisher sends it unpadded."""
    codec = Codec(UInt8)
    assert len(serialize_message(UInt8(data=7))) == 8
    assert codec.encode((7,)) == CDR_LE_HEADER + b'\x07\x00\x00\x00'
    assert Codec(Empty).encode(()) == serialize_message(Empty())[:5] + bytes(3)
    for data in (CDR_LE_HEADER + b'\x07', CDR_LE_HEADER + b'\x07\xaa\xbb\xcc'):
        assert codec.decode(data) == (7,)
    for extra in (b'\x00', b'\x00\x00', b'\x00' * 4, b'\x00' * 7):
        with pytest.raises(WireError, match='after the message'):
            codec.decode(CDR_LE_HEADER + b'\x07' + extra)
    assert len(Codec(Clock).encode((1, 2))) == len(serialize_message(Clock())) == 12


def test_trailing_bytes():
    """Only padding is accepted after a message: up to 3 bytes ending at a multiple of 4, or
    exactly the length serialize_message gives (it counts empty sequences as aligned)."""
    codec = Codec(FlightMode)
    data = _flight_mode_bytes()
    assert len(data) % 4 == 0
    for extra in range(1, 9):
        with pytest.raises(WireError, match=f'{extra} bytes after the message'):
            codec.decode(data + bytes(extra))
    odd = serialize_message(String(data='ab'))  # 11 bytes: one padding byte allowed, not two
    assert Codec(String).decode(odd + b'\xff') == ('ab',)
    with pytest.raises(WireError, match='2 bytes after'):
        Codec(String).decode(odd + b'\x00\x00')
    empty = Float64MultiArray()  # rclpy: 20 bytes, the last 4 never written
    assert len(serialize_message(empty)) == 20
    assert Codec(Float64MultiArray).decode(serialize_message(empty)) == ((), 0, ())
    assert Codec(Float64MultiArray).decode(Codec(Float64MultiArray).encode(((), 0, ()))[:16])


def test_empty_sequences_count_like_rclpy():
    """get_serialized_size aligns an empty float64[]; the wire does not: 12 bytes more here."""
    message = JointState(velocity=[1.0])
    message.header.frame_id = 'abcd'
    codec = Codec(JointState)
    theirs = serialize_message(message)
    assert len(theirs) == 60
    ours = codec.encode(codec.flatten(message))
    assert_same_wire(ours, theirs, message)
    assert codec.decode(ours[:48]) == codec.decode(theirs) == codec.flatten(message)


def test_encode_wrong_count():
    codec = Codec(Odometry)
    values = codec.flatten(Odometry())
    with pytest.raises(WireError, match='88 values, expected 89'):
        codec.encode(values[:-1])
    with pytest.raises(WireError, match='90 values, expected 89'):
        codec.encode((*values, 0.0))


@pytest.mark.parametrize(('message_type', 'field', 'value', 'match'), [
    (Odometry, 'pose.pose.position.x', '1.0', 'pose.pose.position.x'),
    (Odometry, 'twist.covariance[35]', None, r'twist\.covariance\[35\]'),
    (Odometry, 'header.stamp.sec', 1.5, 'header.stamp.sec'),
    (Odometry, 'header.stamp.nanosec', -1, 'header.stamp.nanosec'),
    (Odometry, 'header.frame_id', b'odom', 'header.frame_id: expected a str'),
    (Odometry, 'child_frame_id', 'a\x00b', 'child_frame_id: a string with a NUL'),
    (FlightMode, 'mode', 256, 'mode'),
    (FlightMode, 'reason', -1, 'reason'),
    (FlightMode, 'motors_off[1]', 2, r'motors_off\[1\]: expected a bool'),
    (FlightMode, 'detail', 7, 'detail: expected a str'),
    (TrajectorySetpoint, 'plan_id', 1 << 32, 'plan_id'),
    (Float64MultiArray, 'data', (1.0, 'x'), r'data: \[1\]'),
    (Float64MultiArray, 'data', 5.0, 'data: expected a sequence'),
    (Float64MultiArray, 'layout.dim', (('m', 4),), r'layout\.dim: \[0\]: 2 values'),
    (Float64MultiArray, 'layout.dim', (('m', 4, -4),), r'layout\.dim: \[0\]: stride'),
])
def test_encode_bad_value_names_the_field(message_type, field, value, match):
    codec = Codec(message_type)
    values = list(codec.flatten(Random(2).message(message_type)))
    values[codec.index(field)] = value
    with pytest.raises(WireError, match=match):
        codec.encode(values)


def test_encode_accepts_numpy_and_plain_sequences():
    np = pytest.importorskip('numpy')
    codec = Codec(ControllerState)
    message = Random(3).message(ControllerState)
    values = list(codec.flatten(message))
    i = codec.index('saturated[0]')
    values[i:i + 4] = np.array([True, False, True, True])
    message.saturated = [True, False, True, True]
    assert codec.encode(values) == codec.encode(codec.flatten(message))
    multiarray = Codec(Float64MultiArray)
    assert (multiarray.encode(((), 0, np.array([1.0, 2.0])))
            == multiarray.encode(((), 0, [1.0, 2.0])))
