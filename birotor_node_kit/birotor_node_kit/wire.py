"""A compiled CDR codec for ROS 2 messages: bytes <-> a flat tuple of leaf values, with struct.

Why: rclpy's conversion between Python message objects and CDR costs 20-40 us per message on
the project's 2-core machine (``deserialize_message(b, Odometry)`` about 39 us, building an
Odometry object 15-30 us), and the lock-step graph moves some twenty messages per 10 ms control
step. rclpy publishes pre-serialized ``bytes`` (``publisher.publish(data)``) and hands them to
``create_subscription(..., raw=True)``; a :class:`Codec` turns those bytes into a flat tuple
and back in a few microseconds.

Why not a library: rosbags' CDR serde and mcap_ros2's dynamic serialiser do the same job. On
the per-step messages (``python ros_ws/tools/bench_codec.py``, us per message, best of 7):

================== ====== ====== ======= =========
message            ours   rclpy  rosbags mcap_ros2
================== ====== ====== ======= =========
Odometry decode      2.8    51     11.4    43.8
Odometry encode      2.5    14      6.9    78.0
FlightMode decode    1.8    17      5.7    10.6
FlightMode encode    2.1     7.8    4.3    23.0
TrajectorySetpoint   1.3    28      7.5    19.0 (decode; encode 1.3 / 11 / 4.8 / 40)
ControllerState      1.7    22      7.8    18.7 (decode; encode 1.8 / 9.6 / 5.7 / 42)
all six, decode     10     242     54     181
all six, encode     10      79     27     205
================== ====== ====== ======= =========

and through the graph (the main demo in lock-step, one process per node, pinned, two
alternating pairs of runs with the conversions on rosbags instead): 19-21 % more CPU per
control step in all (2840 -> 3369 us, 2508 -> 3030 us), which on a graph whose two CPUs are
both busy is as much real-time factor lost. So this module stays.

Wire format: little-endian plain CDR (XCDR1), as rmw_fastrtps writes it for ROS 2. A 4-byte
encapsulation header (00 01 00 00: the only one decode accepts), then the members in order,
each primitive aligned to its own size (1, 2, 4 or 8) counted from the byte after the header;
strings are a uint32 length (the terminating NUL included), the UTF-8 bytes and a NUL;
sequences a uint32 count and the elements; an empty type has one uint8 (rosidl's
structure_needs_at_least_one_member). An empty primitive sequence is not aligned (Fast CDR
skips empty arrays).

The flat tuple: one value per primitive (bool; int for the integer types and for byte/octet
and char, 0..255; float for float32/float64), per element of a fixed array of primitives or
strings (``covariance[0]`` .. ``covariance[35]``) and per string (str). A sequence of
primitives or strings is one leaf holding a tuple; a sequence or fixed array of messages is
one leaf holding a tuple of the element type's flat tuples. :attr:`Codec.fields` names the
leaves in wire order, :meth:`Codec.index` finds one.

Padding: ``serialize_message``'s buffer is as long as rosidl_typesupport_fastrtps's size
estimate: for a "plain" type (fixed size, C layout equal to the CDR layout, e.g. std_msgs/UInt8)
the size padded to a multiple of 4; for the others the exact size, except that the estimate
aligns an empty sequence of 2, 4 or 8-byte primitives, which the wire does not (an empty
Float64MultiArray: 20 bytes, 16 written). The bytes it does not write and the alignment
padding are uninitialised memory; a publisher sends the written bytes only. encode gives
``serialize_message``'s length with zero padding, so its output equals ``serialize_message``'s
everywhere but in padding bytes. decode accepts the message alone, followed by 1-3 bytes that
end the buffer at a multiple of 4, or padded to ``serialize_message``'s length (the padding's
content is ignored); any other trailing byte is a WireError.

Stricter than rclpy: decode rejects a string length 0, a string without its NUL or with an
embedded NUL, invalid UTF-8 and a boolean byte other than 0 or 1 (rclpy reads all of them);
encode rejects a string with a NUL in it (rclpy would cut it there).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
import importlib
import re
import struct
from typing import Any

from rosidl_parser import definition as idl

CDR_LE_HEADER = b'\x00\x01\x00\x00'
_BODY = len(CDR_LE_HEADER)  # alignment is counted from the byte after the header

# rosidl basic type -> (struct code, size, value class)
_BASIC: dict[str, tuple[str, int, str]] = {
    'boolean': ('B', 1, 'bool'), 'octet': ('B', 1, 'byte'), 'char': ('B', 1, 'byte'),
    'uint8': ('B', 1, 'int'), 'int8': ('b', 1, 'int'),
    'int16': ('h', 2, 'int'), 'uint16': ('H', 2, 'int'), 'short': ('h', 2, 'int'),
    'unsigned short': ('H', 2, 'int'),
    'int32': ('i', 4, 'int'), 'uint32': ('I', 4, 'int'), 'long': ('i', 4, 'int'),
    'unsigned long': ('I', 4, 'int'),
    'int64': ('q', 8, 'int'), 'uint64': ('Q', 8, 'int'), 'long long': ('q', 8, 'int'),
    'unsigned long long': ('Q', 8, 'int'),
    'float': ('f', 4, 'float'), 'double': ('d', 8, 'float'),
}
_BOOL_IN = {0: False, 1: True}  # a KeyError on any other byte
_BOOL_OUT = {False: 0, True: 1}  # bool, numpy.bool_ and 0 / 1; KeyError otherwise
_STRING_MIN = 5  # uint32 length and the NUL


class WireError(ValueError):
    """Bytes that are not a valid CDR message of the codec's type (truncated, bad header, bad
    string/sequence length), or values that cannot be encoded as one (wrong count, type or
    range; the message names the field)."""


@dataclass(frozen=True)
class _Leaf:
    """One value of the flat tuple and how it is on the wire.

    kind: 'prim', 'string', 'prim_seq', 'string_seq' or 'msg_seq'; code / size / value: the
    struct code, size and value class of a primitive or of a sequence's element; bound: the
    maximum length of a bounded string or sequence; text_bound: that of the strings of a
    string sequence; count: the length of a fixed array of messages (no length on the wire);
    attr / item: where flatten finds the value (a dotted attribute, an array index).
    """

    name: str
    kind: str
    attr: str
    item: int | None = None
    code: str = ''
    size: int = 0
    value: str = ''
    bound: int | None = None
    text_bound: int | None = None
    count: int | None = None
    codec: Codec | None = None


# A type's leaves in wire order, nested messages inlined; None is the hidden uint8 of an
# empty type (structure_needs_at_least_one_member).
_Plan = list[_Leaf | None]
# A run of fixed-layout primitives: (leaf or None, index of the leaf or of the next one).
_Run = list[tuple[_Leaf | None, int]]


def _type_name(message_type: type) -> str:
    package, kind = message_type.__module__.split('.')[:2]
    return f'{package}/{kind}/{message_type.__name__}'


def _members(message_type: type) -> list[tuple[str, Any]]:
    return list(zip(message_type.get_fields_and_field_types(), message_type.SLOT_TYPES,
                    strict=True))


def _message_class(t: idl.NamespacedType) -> type:
    return getattr(importlib.import_module('.'.join(t.namespaces)), t.name)


def _basic(t: idl.BasicType, where: str) -> tuple[str, int, str]:
    try:
        return _BASIC[t.typename]
    except KeyError:
        raise NotImplementedError(f'{where}: {t.typename} is not supported') from None


_CODECS: dict[type, Codec] = {}


def _codec(message_type: type) -> Codec:
    """The codec of a nested message type, compiled once per process."""
    codec = _CODECS.get(message_type)
    if codec is None:
        codec = _CODECS[message_type] = Codec(message_type)
    return codec


def _plan(message_type: type, prefix: str = '', attr: str = '') -> _Plan:
    """The leaves of message_type in wire order, nested messages inlined."""
    members = _members(message_type)
    if not members:
        return [None]
    plan: _Plan = []
    for field, t in members:
        name, path = prefix + field, attr + field
        if isinstance(t, idl.NamespacedType):
            plan += _plan(_message_class(t), name + '.', path + '.')
        elif isinstance(t, idl.BasicType):
            code, size, value = _basic(t, name)
            plan.append(_Leaf(name, 'prim', path, code=code, size=size, value=value))
        elif isinstance(t, idl.AbstractString):
            plan.append(_Leaf(name, 'string', path, bound=_bound(t)))
        elif isinstance(t, idl.Array):
            plan += _array(t, name, path)
        elif isinstance(t, idl.AbstractSequence):
            plan.append(_sequence(t, name, path))
        else:
            raise NotImplementedError(f'{name}: {type(t).__name__} is not supported')
    return plan


def _bound(t: Any) -> int | None:
    return getattr(t, 'maximum_size', None)


def _array(t: idl.Array, name: str, path: str) -> _Plan:
    v = t.value_type
    if isinstance(v, idl.NamespacedType):
        return [_Leaf(name, 'msg_seq', path, count=t.size, codec=_codec(_message_class(v)))]
    if isinstance(v, idl.AbstractString):
        return [_Leaf(f'{name}[{i}]', 'string', path, i, bound=_bound(v)) for i in range(t.size)]
    if isinstance(v, idl.BasicType):
        code, size, value = _basic(v, name)
        return [_Leaf(f'{name}[{i}]', 'prim', path, i, code=code, size=size, value=value)
                for i in range(t.size)]
    raise NotImplementedError(f'{name}: arrays of {type(v).__name__} are not supported')


def _sequence(t: idl.AbstractSequence, name: str, path: str) -> _Leaf:
    v, bound = t.value_type, _bound(t)
    if isinstance(v, idl.NamespacedType):
        return _Leaf(name, 'msg_seq', path, bound=bound, codec=_codec(_message_class(v)))
    if isinstance(v, idl.AbstractString):
        return _Leaf(name, 'string_seq', path, bound=bound, text_bound=_bound(v))
    if isinstance(v, idl.BasicType):
        code, size, value = _basic(v, name)
        return _Leaf(name, 'prim_seq', path, code=code, size=size, value=value, bound=bound)
    raise NotImplementedError(f'{name}: sequences of {type(v).__name__} are not supported')


# ---- rmw_fastrtps's "plain type" rule (the end padding of serialize_message) --------------

def _c_layout(message_type: type) -> tuple[int, int, list[int]]:
    """sizeof, alignment and member offsets of the rosidl C struct (x86-64 / aarch64 ABI)."""
    offset, align, offsets = 0, 1, []
    for _, t in _members(message_type) or [('', idl.BasicType('uint8'))]:
        v = t.value_type if isinstance(t, idl.Array) else t
        if isinstance(v, idl.NamespacedType):
            size, a, _ = _c_layout(_message_class(v))
        elif isinstance(v, idl.BasicType):
            size = a = _basic(v, '')[1]
        else:  # strings and sequences: {data pointer, size, capacity}
            size, a = 24, 8
        if isinstance(t, idl.Array):
            size *= t.size
        offset += -offset % a
        offsets.append(offset)
        offset += size
        align = max(align, a)
    return offset + -offset % align, align, offsets


def _fastrtps_max_size(message_type: type, current: int) -> tuple[int, bool]:
    """(max serialized size, is plain) as rosidl_typesupport_fastrtps_c computes them."""
    initial, plain, last = current, True, 0
    members = _members(message_type) or [('', idl.BasicType('uint8'))]
    for _, t in members:
        v = t.value_type if isinstance(t, idl.Array) else t
        n = t.size if isinstance(t, idl.Array) else 1
        if isinstance(t, idl.AbstractSequence) or isinstance(v, idl.AbstractGenericString):
            return 0, False
        if isinstance(v, idl.NamespacedType):
            last = 0
            for _ in range(n):
                size, inner_plain = _fastrtps_max_size(_message_class(v), current)
                last += size
                current += size
                plain = plain and inner_plain
        else:
            k = _basic(v, '')[1]
            last = n * k
            current += (-current % k if k > 1 else 0) + last
    size = current - initial
    return size, plain and _c_layout(message_type)[2][-1] + last == size


def _estimated_end(plan: _Plan, values: Sequence, o: int) -> int:
    """Offset after values written from absolute offset o, as rosidl_typesupport_fastrtps's
    get_serialized_size counts (serialize_message's length): the wire layout, except that an
    empty primitive sequence is aligned too."""
    leaves = iter(values)
    for leaf in plan:
        if leaf is None:
            o += 1
            continue
        value, kind = next(leaves), leaf.kind
        if kind == 'prim':
            o += -(o - _BODY) % leaf.size + leaf.size
            continue
        if leaf.count is None:
            o += -(o - _BODY) % 4 + 4  # the length
        if kind == 'string':
            o += len(value.encode()) + 1
        elif kind == 'string_seq':
            for text in value:
                o += -(o - _BODY) % 4 + 4 + len(text.encode()) + 1
        elif kind == 'prim_seq':
            o += -(o - _BODY) % leaf.size + len(value) * leaf.size
        else:
            for item in value:
                o = _estimated_end(leaf.codec._plan, item, o)
    return o


def _diverges(plan: _Plan) -> bool:
    """Whether get_serialized_size can count more than the wire (an empty sequence of 2, 4 or
    8-byte primitives), so encode must pad to it."""
    return any(leaf is not None and (leaf.kind == 'prim_seq' and leaf.size > 1 or (
        leaf.kind == 'msg_seq' and leaf.codec._diverges)) for leaf in plan)


# ---- code generation -----------------------------------------------------------------------

def _run_format(items: list[tuple[str, int]], start: int) -> str:
    """struct format of (code, size) items from absolute offset start, alignment included."""
    parts, position = ['<'], start
    for code, size in items:
        pad = -(position - _BODY) % size
        parts.append('x' * pad + code)
        position += pad + size
    return ''.join(parts)


class _Source:
    """Python source of generated functions (called with each line) and their constants."""

    def __init__(self, names: dict[str, Any]) -> None:
        self.lines: list[str] = []
        self.names = names

    def __call__(self, line: str) -> None:
        self.lines.append(line)

    def constant(self, value: Any) -> str:
        name = f'_k{len(self.names)}'
        self.names[name] = value
        return name


def _runs(plan: _Plan) -> list[tuple[_Run, _Leaf | None, int]]:
    """Split a plan into (run of fixed primitives, variable item after it, its leaf index).

    A run is a list of (primitive leaf or None, leaf index); the variable item's uint32
    length, if it has one, is read or written as the run's last member.
    """
    runs, run, index = [], [], 0
    for leaf in plan:
        if leaf is None or leaf.kind == 'prim':
            run.append((leaf, index))
        else:
            runs.append((run, leaf, index))
            run = []
        if leaf is not None:
            index += 1
    if run:
        runs.append((run, None, index))
    return runs


def _items(run: _Run, variable: _Leaf | None) -> list[tuple[str, int]]:
    items = [('x', 1) if leaf is None else (leaf.code, leaf.size) for leaf, _ in run]
    if variable is not None and variable.count is None:
        items.append(('I', 4))
    return items


def _values_in(run: _Run, name: str, first: int, bools: str,
               whole: int | None = None) -> list[str]:
    """Expressions of a run's leaf values: slices of name from first, booleans mapped.

    Decode: name is the unpacked tuple, first 0, whole its length (``*v`` when the leaves are
    all of it). Encode: name is the values, first the index of the run's first leaf (a run's
    leaves are consecutive values).
    """
    leaves = [leaf for leaf, _ in run if leaf is not None]
    if whole == len(leaves) and all(leaf.value != 'bool' for leaf in leaves):
        return [f'*{name}']
    exprs, start = [], None
    for i, leaf in enumerate([*leaves, None], first):
        if leaf is None or leaf.value == 'bool':
            if start is not None:
                exprs.append(f'*{name}[{start}:{i}]' if i - start > 1 else f'{name}[{start}]')
                start = None
            if leaf is not None:
                exprs.append(f'{bools}[{name}[{i}]]')
        elif start is None:
            start = i
    return exprs


def _generate_decode(plan: _Plan, name: str, top: bool, source: _Source) -> None:
    """def name(data[, p]) -> values (top) or (values, p): top checks header and end."""
    out = source
    if top:
        out(f'def {name}(data):')
        out('    end = len(data)')
        out(f'    if data[:{_BODY}] != CDR_LE_HEADER:')
        out('        raise _bad_header(data)')
        out('    try:')
        static: int | None = _BODY
        indent = '        '
    else:
        out(f'def {name}(data, p):')
        out('    end = len(data)')
        static = None
        indent = '    '
    pieces: list[str] = []
    for k, (run, variable, _) in enumerate(_runs(plan)):
        items = _items(run, variable)
        length = ''
        if items:
            v = f'v{k}'
            if static is not None:
                s = struct.Struct(_run_format(items, static))
                out(f'{indent}{v} = {source.constant(s)}.unpack_from(data, {static})')
                static += s.size
            else:
                table = tuple(struct.Struct(_run_format(items, a)) for a in range(8))
                out(f'{indent}s = {source.constant(table)}[p & 7]')
                out(f'{indent}{v} = s.unpack_from(data, p)')
                out(f'{indent}p += s.size')
            pieces += _values_in(run, v, 0, '_BOOL_IN', len(items) - items.count(('x', 1)))
            length = f'{v}[-1]'
        if variable is None:
            continue
        if static is not None:
            out(f'{indent}p = {static}')
            static = None
        a = f'a{k}'
        _decode_variable(variable, a, length, indent, source)
        pieces.append(a)
    if static is not None:
        out(f'{indent}p = {static}')
    values = f"({', '.join(pieces)}{',' if len(pieces) == 1 else ''})"
    if not top:
        out(f'    return {values}, p')
        return
    out(f'{indent}r = {values}')
    out(f'{indent}if p != end and (end - p > 3 or end & 3) and end != LENGTH(r):')
    out(f"{indent}    raise WireError(f'{{end - p}} bytes after the message')")
    out(f'{indent}return r')
    out('    except WireError as error:')
    out("        raise WireError(f'{TYPE}: {error}') from None")
    out('    except struct.error as error:')
    out("        raise WireError(f'{TYPE}: truncated ({end} bytes): {error}') from None")
    out('    except KeyError as error:')
    out("        raise WireError(f'{TYPE}: a boolean byte is {error}, not 0 or 1') from None")


def _decode_variable(leaf: _Leaf, a: str, length: str, indent: str, source: _Source) -> None:
    out, name = source, leaf.name
    if leaf.kind == 'string':
        out(f'{indent}{a}, p = _read_string(data, p, {length}, end, {leaf.bound}, {name!r})')
        return
    out(f'{indent}n = {length if leaf.count is None else leaf.count}')
    if leaf.bound is not None:
        out(f'{indent}if n > {leaf.bound}:')
        out(f"{indent}    raise WireError(f'{name}: {{n}} elements, bound {leaf.bound}')")
    if leaf.kind == 'string_seq':
        out(f'{indent}{a}, p = _read_strings(data, p, n, end, {leaf.text_bound}, {name!r})')
        return
    if leaf.kind == 'msg_seq':
        codec = leaf.codec
        assert codec is not None
        out(f'{indent}if n * {codec._min_size} > end - p:')
        out(f"{indent}    raise WireError(f'{name}: {{n}} elements cannot fit in {{end - p}} "
            "bytes')")
        out(f'{indent}items = []')
        out(f'{indent}for _ in range(n):')
        out(f'{indent}    x, p = {source.constant(codec._decode_at)}(data, p)')
        out(f'{indent}    items.append(x)')
        out(f'{indent}{a} = tuple(items)')
        return
    k = leaf.size
    out(f'{indent}if n:')
    if k > 1:
        out(f'{indent}    p += ({_BODY} - p) % {k}')
    out(f'{indent}    q = p + n * {k}')
    out(f'{indent}    if q > end:')
    out(f"{indent}        raise WireError(f'{name}: {{n}} elements cannot fit in {{end - p}} "
        "bytes')")
    if leaf.value == 'bool':
        out(f'{indent}    {a} = tuple(map(_BOOL_IN.__getitem__, data[p:q]))')
    elif leaf.code == 'B':
        out(f'{indent}    {a} = tuple(data[p:q])')
    else:
        out(f"{indent}    {a} = struct.unpack_from(f'<{{n}}{leaf.code}', data, p)")
    out(f'{indent}    p = q')
    out(f'{indent}else:')
    out(f'{indent}    {a} = ()')


def _generate_encode(plan: _Plan, name: str, top: bool, padding: int, source: _Source) -> None:
    """def name(v) -> bytes (top) or name(v, o) -> (bytes, o), o the absolute offset.

    top pads the end to serialize_message's length: padding zero bytes (a plain type), or
    up to LENGTH(v) when an empty primitive sequence made get_serialized_size count more.
    """
    out = source
    count = sum(leaf is not None for leaf in plan)
    out(f'def {name}(v{"" if top else ", o"}):')
    out(f'    if len(v) != {count}:')
    out(f"        raise WireError(f'{{TYPE}}: {{len(v)}} values, expected {count}')")
    indent = '    '
    diverges = top and _diverges(plan)
    if top:
        out('    try:')
        indent = '        '
        if diverges:
            out(f'{indent}d = False')
    static: int | None = _BODY if top else None
    chunks = ['CDR_LE_HEADER'] if top else []
    for k, (run, variable, index) in enumerate(_runs(plan)):
        if variable is not None:
            _prepare_variable(variable, index, k, indent, source)
        items = _items(run, variable)
        if items:
            args = _values_in(run, 'v', run[0][1] if run else index, '_BOOL_OUT')
            if variable is not None and variable.count is None:
                args.append(f'n{k} + 1' if variable.kind == 'string' else f'n{k}')
            c = f'c{k}'
            if static is not None:
                s = struct.Struct(_run_format(items, static))
                out(f"{indent}{c} = {source.constant(s)}.pack({', '.join(args)})")
                static += s.size
            else:
                table = tuple(struct.Struct(_run_format(items, a)) for a in range(8))
                out(f'{indent}s = {source.constant(table)}[o & 7]')
                out(f"{indent}{c} = s.pack({', '.join(args)})")
                out(f'{indent}o += s.size')
            chunks.append(c)
        if variable is None:
            continue
        if static is not None:
            out(f'{indent}o = {static}')
            static = None
        chunks += _encode_variable(variable, k, indent, source, diverges)
    if padding:
        chunks.append(repr(bytes(padding)))
    if diverges:
        chunks.append("bytes(LENGTH(v) - o) if d else b''")
    joined = f"b''.join(({', '.join(chunks)},))" if chunks else "b''"
    if not top:
        out(f'    return {joined}, o')
        return
    out(f'{indent}return {joined}')
    out('    except (struct.error, TypeError, ValueError, AttributeError, OverflowError,')
    out('            KeyError, IndexError) as error:')  # WireError is a ValueError
    out('        raise DIAGNOSE(v, error) from None')


def _prepare_variable(leaf: _Leaf, index: int, k: int, indent: str, source: _Source) -> None:
    """Read a variable item's value and length before the run that carries the length."""
    out, name = source, leaf.name
    if leaf.kind == 'string':
        out(f'{indent}x{k} = v[{index}].encode()')
        out(f'{indent}n{k} = len(x{k})')
        out(f"{indent}if b'\\x00' in x{k}:")
        out(f"{indent}    raise WireError(f'{name}: a string with a NUL in it')")
    else:
        out(f'{indent}x{k} = v[{index}]')
        out(f'{indent}n{k} = len(x{k})')
    if leaf.count is not None:
        out(f'{indent}if n{k} != {leaf.count}:')
        out(f"{indent}    raise WireError(f'{name}: {{n{k}}} elements, expected {leaf.count}')")
    if leaf.bound is not None:
        out(f'{indent}if n{k} > {leaf.bound}:')
        out(f"{indent}    raise WireError(f'{name}: length {{n{k}}} above the bound "
            f"{leaf.bound}')")


def _encode_variable(leaf: _Leaf, k: int, indent: str, source: _Source,
                     diverges: bool) -> list[str]:
    """Lines writing a variable item after its length; returns its chunk expressions.

    diverges: set d when get_serialized_size may count more than is written (top level).
    """
    out, x, n = source, f'x{k}', f'n{k}'
    if leaf.kind == 'string':
        out(f'{indent}o += {n} + 1')
        return [x, '_NUL']
    e = f'e{k}'
    if leaf.kind == 'string_seq':
        out(f'{indent}{e}, o = _write_strings({x}, o, {leaf.text_bound}, {leaf.name!r})')
    elif leaf.kind == 'msg_seq':
        codec = leaf.codec
        assert codec is not None
        out(f'{indent}parts = []')
        out(f'{indent}for item in {x}:')
        out(f'{indent}    c, o = {source.constant(codec._encode_at)}(item, o)')
        out(f'{indent}    parts.append(c)')
        out(f"{indent}{e} = b''.join(parts)")
        if diverges and codec._diverges:
            out(f'{indent}d = d or bool(parts)')
    elif leaf.code == 'B':
        table = 'map(_BOOL_OUT.__getitem__, {x})' if leaf.value == 'bool' else '{x}'
        out(f'{indent}{e} = bytes({table.format(x=x)})')
        out(f'{indent}o += {n}')
    else:
        out(f'{indent}if {n}:')
        out(f'{indent}    pad = ({_BODY} - o) % {leaf.size}')
        out(f"{indent}    {e} = struct.pack(f'<{{pad}}x{{{n}}}{leaf.code}', *{x})")
        out(f'{indent}    o += pad + {n} * {leaf.size}')
        out(f'{indent}else:')
        out(f"{indent}    {e} = b''")
        if diverges and leaf.size > 1:
            out(f'{indent}    d = True')
    return [e]


def _bad_header(data: bytes | bytearray | memoryview) -> WireError:
    head = bytes(data[:_BODY])
    if len(head) < _BODY:
        return WireError(f'{len(data)} bytes: too short for a CDR message')
    if len(data) == _BODY:
        # A header and nothing else. Fast DDS pads a serialized payload to a multiple of 4
        # bytes, so a 1- to 3-byte payload (no message at all) arrives as these 4 bytes;
        # '00 00' here is that padding, not a big-endian header.
        return WireError(f"{len(data)} bytes ({head.hex(' ')}): too short for a CDR message "
                         '(a payload shorter than 4 bytes arrives padded to 4)')
    hint = ' (big-endian CDR is not supported)' if head[:2] == b'\x00\x00' else ''
    return WireError(f"CDR encapsulation header {head.hex(' ')}{hint}: expected "
                     f"{CDR_LE_HEADER.hex(' ')} (little-endian plain CDR)")


def _read_string(data: bytes | bytearray | memoryview, p: int, n: int, end: int,
                 bound: int | None, name: str) -> tuple[str, int]:
    """A CDR string of length n (NUL included) at p: (the str, the offset after it)."""
    q = p + n - 1
    if n == 0 or q >= end:
        why = 'length 0' if n == 0 else f'length {n} past the end ({end - p} bytes left)'
        raise WireError(f'{name}: string {why}')
    if data[q]:
        raise WireError(f'{name}: string without its NUL')
    try:
        text = str(data[p:q], 'utf-8')
    except UnicodeDecodeError as error:
        raise WireError(f'{name}: string is not UTF-8 ({error.reason})') from None
    if '\x00' in text:
        raise WireError(f'{name}: string with a NUL in it')
    if bound is not None and n - 1 > bound:
        raise WireError(f'{name}: string of {n - 1} bytes, bound {bound}')
    return text, q + 1


def _read_strings(data: bytes | bytearray | memoryview, p: int, count: int, end: int,
                  bound: int | None, name: str) -> tuple[tuple[str, ...], int]:
    """A sequence of count strings at p: (the strs, the offset after them)."""
    if count * _STRING_MIN > end - p:
        raise WireError(f'{name}: {count} strings cannot fit in {end - p} bytes')
    texts = []
    for i in range(count):
        p += -(p - _BODY) % 4
        (n,) = struct.unpack_from('<I', data, p)
        text, p = _read_string(data, p + 4, n, end, bound, f'{name}[{i}]')
        texts.append(text)
    return tuple(texts), p


def _write_strings(texts: Sequence[str], o: int, bound: int | None,
                   name: str) -> tuple[bytes, int]:
    """A sequence of strings (its count written before) from offset o: (bytes, offset after)."""
    parts = []
    for i, text in enumerate(texts):
        data = text.encode()
        if b'\x00' in data or (bound is not None and len(data) > bound):
            raise WireError(f'{name}[{i}]: a string with a NUL in it or above the bound {bound}')
        pad = -(o - _BODY) % 4
        parts.append(struct.pack(f'<{pad}xI', len(data) + 1) + data + b'\x00')
        o += pad + 4 + len(data) + 1
    return b''.join(parts), o


def _min_size(plan: _Plan) -> int:
    """Fewest bytes an instance takes (no alignment): bounds the count of a sequence."""
    size = 0
    for leaf in plan:
        if leaf is None or leaf.kind == 'prim':
            size += 1 if leaf is None else leaf.size
        elif leaf.kind == 'string':
            size += _STRING_MIN
        elif leaf.count is not None:
            size += leaf.count * leaf.codec._min_size
        else:
            size += 4
    return size


class Codec:
    """A compiled little-endian CDR (XCDR1, what Fast DDS / rmw_fastrtps writes for ROS 2)
    codec for one ROS message type, working on a FLAT tuple of the type's leaf values.

    ``Codec(nav_msgs.msg.Odometry)`` compiles once (generated code, one ``struct.Struct`` per
    run of fixed-layout primitives and per alignment of its start); then

    - ``decode(data: bytes | bytearray | memoryview) -> tuple``: the flat tuple, or WireError;
    - ``encode(values: Sequence) -> bytes``: the CDR of serialize_message, or WireError
      naming the bad field;

    each a few microseconds (they are the generated functions themselves, instance
    attributes: no method call in between). See the module docstring for the leaves and
    the padding.
    """

    fields: tuple[str, ...]

    def __init__(self, message_type: type) -> None:
        self.message_type = message_type
        self._type = _type_name(message_type)
        plan = _plan(message_type)
        self._leaves = tuple(leaf for leaf in plan if leaf is not None)
        self.fields = tuple(leaf.name for leaf in self._leaves)
        self._index = {name: i for i, name in enumerate(self.fields)}
        self._plan = plan
        self._min_size = _min_size(plan)
        self._diverges = _diverges(plan)
        size, plain = _fastrtps_max_size(message_type, 0)
        # serialize_message's length of a plain type: its fixed size padded to 4
        self._plain_length = (_BODY + size + 3) & ~3 if plain else None
        names: dict[str, Any] = {
            'struct': struct, 'WireError': WireError, 'CDR_LE_HEADER': CDR_LE_HEADER,
            'TYPE': self._type, 'DIAGNOSE': self._diagnose, 'LENGTH': self._serialized_length,
            '_NUL': b'\x00', '_BOOL_IN': _BOOL_IN, '_BOOL_OUT': _BOOL_OUT,
            '_bad_header': _bad_header,
            '_read_string': _read_string, '_read_strings': _read_strings,
            '_write_strings': _write_strings,
        }
        source = _Source(names)
        _generate_decode(plan, 'decode', True, source)
        _generate_decode(plan, 'decode_at', False, source)
        padding = self._plain_length - _BODY - size if plain else 0
        _generate_encode(plan, 'encode', True, padding, source)
        _generate_encode(plan, 'encode_at', False, 0, source)
        exec(compile('\n'.join(source.lines), f'<wire codec {self._type}>', 'exec'), names)
        self.decode: Callable[[bytes | bytearray | memoryview], tuple] = names['decode']
        self.encode: Callable[[Sequence], bytes] = names['encode']
        self._decode_at = names['decode_at']
        self._encode_at = names['encode_at']

    def __repr__(self) -> str:
        return f'Codec({self._type}, {len(self.fields)} leaves)'

    def index(self, name: str) -> int:
        """Position of a leaf in the flat tuple; KeyError naming the valid names if unknown."""
        try:
            return self._index[name]
        except KeyError:
            raise KeyError(self._unknown(name)) from None

    def _unknown(self, name: str) -> str:
        """KeyError text: the names under the longest known prefix of name."""
        prefix = name
        while prefix and not any(f.startswith((prefix + '.', prefix + '[')) for f in self.fields):
            prefix = prefix[:max(prefix.rfind('.'), prefix.rfind('['), 0)]
        where = f'under {prefix!r}' if prefix else 'its fields are'
        return (f"{self._type} has no leaf {name!r}; {where}: "
                f"{', '.join(_next_names(prefix, self.fields))}")

    def flatten(self, message: Any) -> tuple:
        """The flat tuple of a Python message object of this type (not for hot paths)."""
        values = []
        for leaf in self._leaves:
            value = message
            for attr in leaf.attr.split('.'):
                value = getattr(value, attr)
            if leaf.item is not None:
                value = value[leaf.item]
            values.append(_flat_value(leaf, value))
        return tuple(values)

    def _serialized_length(self, values: Sequence) -> int:
        """The length of serialize_message's buffer for these values (padding included)."""
        return self._plain_length or _estimated_end(self._plan, values, _BODY)

    def _diagnose(self, values: Sequence, error: Exception) -> WireError:
        """The WireError for values that encode could not write: the first bad field."""
        problem = self._problem(values) or f'cannot encode: {error}'
        return WireError(f'{self._type}: {problem}')

    def _problem(self, values: Sequence) -> str | None:
        if len(values) != len(self._leaves):
            return f'{len(values)} values, expected {len(self._leaves)}'
        for leaf, value in zip(self._leaves, values, strict=True):
            problem = _leaf_problem(leaf, value)
            if problem:
                return f'{leaf.name}: {problem}'
        return None


def _next_names(prefix: str, fields: Iterable[str]) -> list[str]:
    """The distinct names one level below prefix ('' the top), an array's as name[i]."""
    names: dict[str, None] = {}
    for field in fields:
        if prefix and not field.startswith((prefix + '.', prefix + '[')):
            continue
        head, bracket = re.match(r'(\.?[^.[]*)(\[)?', field[len(prefix):]).groups()
        names[prefix + head + ('[i]' if bracket else '')] = None
    return list(names)


def _flat_value(leaf: _Leaf, value: Any) -> Any:
    if leaf.kind == 'prim':
        return _primitive(leaf.value, value)
    if leaf.kind == 'string':
        return value
    if leaf.kind == 'string_seq':
        return tuple(value)
    if leaf.kind == 'prim_seq':
        return tuple(_primitive(leaf.value, v) for v in value)
    return tuple(leaf.codec.flatten(item) for item in value)


def _primitive(kind: str, value: Any) -> Any:
    if kind == 'float':
        return float(value)
    if kind == 'bool':
        return bool(value)
    if kind == 'byte' and isinstance(value, (bytes, str)):  # octet: bytes; IDL char: str
        return ord(value)
    return int(value)


def _leaf_problem(leaf: _Leaf, value: Any) -> str | None:
    """Why value cannot be written as leaf, or None."""
    if leaf.kind == 'prim':
        return _primitive_problem(leaf, value)
    if leaf.kind == 'string':
        return _string_problem(value, leaf.bound)
    try:
        items = list(value)
    except TypeError:
        return f'expected a sequence, got {value!r:.60}'
    if leaf.count is not None and len(items) != leaf.count:
        return f'{len(items)} elements, expected {leaf.count}'
    if leaf.bound is not None and len(items) > leaf.bound:
        return f'{len(items)} elements, bound {leaf.bound}'
    for i, item in enumerate(items):
        if leaf.kind == 'prim_seq':
            problem = _primitive_problem(leaf, item)
        elif leaf.kind == 'string_seq':
            problem = _string_problem(item, leaf.text_bound)
        else:
            problem = (f'expected a flat tuple, got {item!r:.60}'
                       if not isinstance(item, Sequence) else leaf.codec._problem(item))
        if problem:
            return f'[{i}]: {problem}'
    return None


def _primitive_problem(leaf: _Leaf, value: Any) -> str | None:
    if leaf.value == 'bool':
        try:
            return None if value in _BOOL_OUT else f'expected a bool, got {value!r:.60}'
        except TypeError:
            return f'expected a bool, got {value!r:.60}'
    try:
        struct.pack('<' + leaf.code, value)
    except (struct.error, OverflowError, TypeError) as error:
        return f'{error} (got {value!r:.60})'
    return None


def _string_problem(value: Any, bound: int | None) -> str | None:
    if not isinstance(value, str):
        return f'expected a str, got {value!r:.60}'
    try:
        data = value.encode()
    except UnicodeEncodeError as error:
        return f'not encodable as UTF-8 ({error.reason})'
    if b'\x00' in data:
        return 'a string with a NUL in it'
    if bound is not None and len(data) > bound:
        return f'{len(data)} bytes, bound {bound}'
    return None

