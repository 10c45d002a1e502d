"""The rosbag2 (Jazzy) MCAP bag layout, in plain Python (no rclpy).

Everything a recorder needs to write a bag that ``ros2 bag info`` / ``ros2 bag play`` of a real
Jazzy accept, checked against rosbag2's sources (jazzy):

* ``rosbag2_storage_mcap/src/mcap_storage.cpp``: header profile ``ros2``; one Schema per type
  (name ``pkg/msg/Type``, encoding ``ros2msg``); one Channel per topic (message encoding ``cdr``,
  metadata ``offered_qos_profiles`` = ``YAML::Dump`` of the publishers' QoS list and
  ``topic_type_hash``); Message log_time = receive time, publish_time = send time; a Metadata
  record named ``rosbag2`` with the key ``serialized_metadata`` = ``YAML::Dump`` of the bag
  metadata (written at open and again at close; readers take the last one).
* ``rosbag2_cpp/.../local_message_definition_source.cpp``: the schema text is the type's ``.msg``
  file, then for each dependency (a ``std::set``, so sorted, depth first, each type once) a
  newline, a line of 80 ``=``, ``MSG: pkg/Type`` and that type's text.
* ``rosbag2_storage/src/rosbag2_storage/qos.cpp`` and ``include/rosbag2_storage/yaml.hpp``:
  metadata version 9; QoS policies as strings (``keep_last``, ``reliable``, ``transient_local``,
  ``automatic``, ``unknown``...), durations as ``{sec, nsec}``; in ``metadata.yaml`` the
  ``offered_qos_profiles`` of a topic is a YAML list (version >= 9), in the MCAP channel metadata
  it is a YAML string.

The YAML is emitted the way yaml-cpp's block emitter writes it (2-space indents, sequences
indented under their key, ``""`` for empty strings, ``~`` for null), so the files look like the
ones rosbag2 writes; any YAML parser reads them.
"""

from __future__ import annotations

from collections.abc import Callable
import json
import os
import re

STORAGE_IDENTIFIER = 'mcap'
METADATA_VERSION = 9
MCAP_PROFILE = 'ros2'
SCHEMA_ENCODING_MSG = 'ros2msg'
SCHEMA_ENCODING_IDL = 'ros2idl'
MESSAGE_ENCODING = 'cdr'
METADATA_RECORD_NAME = 'rosbag2'
METADATA_RECORD_KEY = 'serialized_metadata'
METADATA_FILE = 'metadata.yaml'
STATS_FILE = 'recording_stats.json'

# RMW_DURATION_INFINITE as rosbag2 writes it: {sec: 9223372036, nsec: 854775807}.
DURATION_INFINITE_NS = 0x7FFFFFFFFFFFFFFF
# std::chrono::nanoseconds::max(): rosbag2's starting_time before the first message.
TIME_MAX_NS = 0x7FFFFFFFFFFFFFFF

HISTORY = {0: 'system_default', 1: 'keep_last', 2: 'keep_all', 3: 'unknown'}
RELIABILITY = {0: 'system_default', 1: 'reliable', 2: 'best_effort', 3: 'unknown',
               4: 'best_available'}
DURABILITY = {0: 'system_default', 1: 'transient_local', 2: 'volatile', 3: 'unknown',
              4: 'best_available'}
LIVELINESS = {0: 'system_default', 1: 'automatic', 3: 'manual_by_topic', 4: 'unknown',
              5: 'best_available'}

DELIMITER = '=' * 80 + '\n'

#: A QoS policy: its rosbag2 string, or its rmw integer (rclpy's policies are IntEnums).
Policy = str | int


class DefinitionNotFoundError(LookupError):
    """No .msg (nor .idl) definition is installed for a type."""


# --------------------------------------------------------------------------------------------
# Durations and QoS
# --------------------------------------------------------------------------------------------

def duration_dict(nanoseconds: int) -> dict:
    """A duration as rosbag2 writes it (rmw_time_t: sec, nsec)."""
    ns = int(nanoseconds)
    if ns < 0:
        ns = 0
    return {'sec': ns // 1_000_000_000, 'nsec': ns % 1_000_000_000}


def duration_ns(node: dict) -> int:
    """Inverse of duration_dict (rosbag2 maps the Foxy-era infinities to infinite)."""
    sec, nsec = int(node['sec']), int(node['nsec'])
    if (sec, nsec) in ((0x7FFFFFFF, 0xFFFFFFFF), (0x7FFFFFFF, 0x7FFFFFFF)):
        return DURATION_INFINITE_NS
    return min(sec * 1_000_000_000 + nsec, DURATION_INFINITE_NS)


def _policy_name(table: dict[int, str], value: Policy) -> str:
    if isinstance(value, str):
        return value
    value = int(getattr(value, 'value', value))
    return table.get(value, 'unknown')


def qos_dict(history: Policy = 'keep_last', depth: int = 10, reliability: Policy = 'reliable',
             durability: Policy = 'volatile', deadline_ns: int = DURATION_INFINITE_NS,
             lifespan_ns: int = DURATION_INFINITE_NS, liveliness: Policy = 'automatic',
             liveliness_lease_duration_ns: int = DURATION_INFINITE_NS,
             avoid_ros_namespace_conventions: bool = False) -> dict:
    """One QoS profile in rosbag2's (version 9) YAML shape, keys in rosbag2's order.

    Policies may be given as rosbag2 strings, as rmw enum integers or as rclpy enums.
    """
    return {
        'history': _policy_name(HISTORY, history),
        'depth': int(depth),
        'reliability': _policy_name(RELIABILITY, reliability),
        'durability': _policy_name(DURABILITY, durability),
        'deadline': duration_dict(deadline_ns),
        'lifespan': duration_dict(lifespan_ns),
        'liveliness': _policy_name(LIVELINESS, liveliness),
        'liveliness_lease_duration': duration_dict(liveliness_lease_duration_ns),
        'avoid_ros_namespace_conventions': bool(avoid_ros_namespace_conventions),
    }


def serialize_qos_profiles(profiles: list[dict]) -> str:
    """The channel metadata value ``offered_qos_profiles`` (``YAML::Dump`` of the list)."""
    return dump_yaml(list(profiles))


def parse_qos_profiles(value: str | list[dict] | None) -> list[dict]:
    """QoS profiles from a channel's metadata string or a metadata.yaml list."""
    import yaml

    if value is None or value == '':
        return []
    if isinstance(value, str):
        value = yaml.safe_load(value)
    if not value:
        return []
    return [dict(p) for p in value]


# --------------------------------------------------------------------------------------------
# Message definitions (rosbag2_cpp LocalMessageDefinitionSource)
# --------------------------------------------------------------------------------------------

_MSG_FIELD_TYPE_RE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_IDL_FIELD_TYPE_RE = re.compile(r'(?:^|\n)#include\s+(?:"|<)([a-zA-Z0-9_/]+)\.idl(?:"|>)')
_PRIMITIVE_TYPES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32',
    'uint32', 'int64', 'uint64', 'string'})
_ROS_NAME = '[a-zA-Z][a-zA-Z0-9_]*'
_NO_NS_RE = re.compile(f'^({_ROS_NAME})/({_ROS_NAME})$')
_WITH_NS_RE = re.compile(f'^({_ROS_NAME})/({_ROS_NAME})/({_ROS_NAME})$')
_MAX_RECURSION_DEPTH = 50


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """('pkg', 'msg', 'Type') from 'pkg/msg/Type' or 'pkg/Type'."""
    m = _NO_NS_RE.match(type_name)
    if m:
        return m.group(1), 'msg', m.group(2)
    m = _WITH_NS_RE.match(type_name)
    if m:
        return m.group(1), m.group(2), m.group(3)
    raise ValueError(f'invalid message type name: {type_name!r}')


def _msg_dependencies(text: str, package: str) -> list[str]:
    deps = set()
    for m in _MSG_FIELD_TYPE_RE.finditer(text):
        name = m.group(1)
        if name in _PRIMITIVE_TYPES:
            continue
        deps.add(name if '/' in name else f'{package}/{name}')
    return sorted(deps)


def _idl_dependencies(text: str) -> list[str]:
    return sorted({m.group(1) for m in _IDL_FIELD_TYPE_RE.finditer(text)})


def _share_directory(package: str) -> str:
    from ament_index_python.packages import get_package_share_directory

    return get_package_share_directory(package)


class MessageDefinitionSource:
    """Builds the ``ros2msg`` schema text of a type the way rosbag2 does, from the .msg files
    installed under ``<prefix>/share/<pkg>/msg/`` (found with ament_index_python).

    ``share_lookup`` maps a package name to its share directory (tests may pass their own).
    """

    def __init__(self, share_lookup: Callable[[str], str] | None = None) -> None:
        self._share = share_lookup or _share_directory
        self._cache: dict[tuple[str, str], tuple[str, list[str]]] = {}

    def _load(self, type_name: str, fmt: str) -> tuple[str, list[str]]:
        key = (type_name, fmt)
        if key in self._cache:
            return self._cache[key]
        package, namespace, name = split_type_name(type_name)
        try:
            share = self._share(package)
        except Exception as exc:  # PackageNotFoundError and friends
            raise DefinitionNotFoundError(type_name) from exc
        path = os.path.join(share, namespace, name + ('.msg' if fmt == 'msg' else '.idl'))
        try:
            with open(path, encoding='utf-8', newline='') as f:
                text = f.read()
        except OSError as exc:
            raise DefinitionNotFoundError(type_name) from exc
        deps = _msg_dependencies(text, package) if fmt == 'msg' else _idl_dependencies(text)
        self._cache[key] = (text, deps)
        return text, deps

    @staticmethod
    def delimiter(type_name: str, fmt: str) -> str:
        """The separator line before type_name's definition in a concatenated schema."""
        return DELIMITER + ('MSG: ' if fmt == 'msg' else 'IDL: ') + type_name + '\n'

    def _full_text(self, root: str, fmt: str) -> str:
        text, deps = self._load(root, fmt)
        return self._with_dependencies(root, text, deps, fmt)

    def _with_dependencies(self, root: str, text: str, deps: list[str], fmt: str) -> str:
        """``text`` followed by each dependency (depth first, each once) after a delimiter."""
        seen: set[str] = set()

        def append_recursive(text: str, deps: list[str], depth: int) -> str:
            if depth <= 0:
                raise RuntimeError(f'reached max recursion depth resolving definition of {root}')
            result = text
            for dep in deps:
                if dep not in seen:
                    seen.add(dep)
                    dep_text, dep_deps = self._load(dep, fmt)
                    result += ('\n' + self.delimiter(dep, fmt)
                               + append_recursive(dep_text, dep_deps, depth - 1))
            return result

        return append_recursive(text, deps, _MAX_RECURSION_DEPTH)

    def get_full_text(self, type_name: str) -> tuple[str, str]:
        """(encoding, text): ('ros2msg', ...) or, without a .msg, ('ros2idl', ...), or
        ('unknown', '') for a name rosbag2 would not understand either."""
        try:
            return SCHEMA_ENCODING_MSG, self._full_text(type_name, 'msg')
        except DefinitionNotFoundError:
            pass
        except ValueError:
            return 'unknown', ''
        try:
            return SCHEMA_ENCODING_IDL, (self.delimiter(type_name, 'idl')
                                         + self._full_text(type_name, 'idl'))
        except DefinitionNotFoundError:
            return 'unknown', ''


    def get_service_texts(self, service_type: str) -> tuple[str, str]:
        """The ``ros2msg`` texts of a service's request and response ('pkg/srv/Type').

        Each is its half of the installed ``.srv`` file (split at the ``---`` line) followed
        by its dependencies in the layout of :meth:`get_full_text`, which is what the Foxglove
        WebSocket protocol's service schemas carry. DefinitionNotFoundError if no ``.srv``.
        """
        package, namespace, name = split_type_name(service_type)
        try:
            share = self._share(package)
            with open(os.path.join(share, namespace, name + '.srv'), encoding='utf-8',
                      newline='') as f:
                text = f.read()
        except Exception as exc:  # PackageNotFoundError, OSError
            raise DefinitionNotFoundError(service_type) from exc
        parts = _SRV_SEPARATOR_RE.split(text, maxsplit=1)
        request, response = (parts + [''])[:2]
        return tuple(self._with_dependencies(service_type, part,
                                             _msg_dependencies(part, package), 'msg')
                     for part in (request, response))


_SRV_SEPARATOR_RE = re.compile(r'^---[ \t]*(?:\r?\n|$)', re.MULTILINE)


# --------------------------------------------------------------------------------------------
# YAML in yaml-cpp's block style
# --------------------------------------------------------------------------------------------

_PLAIN_SAFE_RE = re.compile(r'^[A-Za-z0-9_./][A-Za-z0-9_./+\-]*$')
_YAML_SPECIAL = re.compile(
    r'^(?:~|null|Null|NULL|true|True|TRUE|false|False|FALSE|yes|Yes|YES|no|No|NO|on|On|ON|'
    r'off|Off|OFF|y|Y|n|N|[-+]?(?:\.[0-9]+|[0-9][0-9_]*(?:\.[0-9_]*)?)(?:[eE][-+]?[0-9]+)?|'
    r'0x[0-9a-fA-F]+|0o[0-7]+|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$')


def _scalar(value: object) -> str:
    if value is None:
        return '~'
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    text = str(value)
    if text == '':
        return '""'
    if _PLAIN_SAFE_RE.match(text) and not _YAML_SPECIAL.match(text):
        return text
    return json.dumps(text)  # a JSON string is a valid YAML double-quoted scalar


def _emit(node: object, indent: int, lines: list[str]) -> None:
    pad = ' ' * indent
    if isinstance(node, dict):
        for key, value in node.items():
            if isinstance(value, (dict, list)) and value:
                lines.append(f'{pad}{_scalar(key)}:')
                _emit(value, indent + 2, lines)
            else:
                lines.append(f'{pad}{_scalar(key)}: {_inline(value)}')
    elif isinstance(node, list):
        for item in node:
            if isinstance(item, (dict, list)) and item:
                sub: list[str] = []
                _emit(item, indent + 2, sub)
                first = sub[0][indent + 2:]
                lines.append(f'{pad}- {first}')
                lines.extend(sub[1:])
            else:
                lines.append(f'{pad}- {_inline(item)}')
    else:
        lines.append(pad + _scalar(node))


def _inline(value: object) -> str:
    if isinstance(value, dict):
        return '{}'
    if isinstance(value, list):
        return '[]'
    return _scalar(value)


def dump_yaml(node: object) -> str:
    """YAML text of ``node`` (dict/list/scalars) as yaml-cpp's ``YAML::Dump`` writes it
    (no trailing newline)."""
    if isinstance(node, (dict, list)) and not node:
        return _inline(node)
    lines: list[str] = []
    _emit(node, 0, lines)
    return '\n'.join(lines)


# --------------------------------------------------------------------------------------------
# Bag metadata (rosbag2_storage::BagMetadata, version 9)
# --------------------------------------------------------------------------------------------

def topic_information(name: str, type_name: str, qos_profiles: list[dict],
                      type_description_hash: str, message_count: int,
                      serialization_format: str = MESSAGE_ENCODING) -> dict:
    """One entry of ``topics_with_message_count``."""
    return {
        'topic_metadata': {
            'name': name,
            'type': type_name,
            'serialization_format': serialization_format,
            'offered_qos_profiles': list(qos_profiles),
            'type_description_hash': type_description_hash,
        },
        'message_count': int(message_count),
    }


def bag_metadata(*, relative_file: str, starting_time_ns: int, duration_ns_: int,
                 message_count: int, topics: list[dict], custom_data: dict | None = None,
                 ros_distro: str = '', compression_format: str = '',
                 compression_mode: str = '') -> dict:
    """The BagMetadata node in rosbag2's key order (yaml.hpp ``convert<BagMetadata>``).

    One bag file, so ``files`` has one entry whose times and count are the bag's.
    ``compression_format``/``compression_mode`` stay empty for MCAP chunk compression:
    rosbag2 only fills them for its own file/message compression (``.mcap.zstd`` files).
    """
    return {
        'version': METADATA_VERSION,
        'storage_identifier': STORAGE_IDENTIFIER,
        'duration': {'nanoseconds': int(duration_ns_)},
        'starting_time': {'nanoseconds_since_epoch': int(starting_time_ns)},
        'message_count': int(message_count),
        'topics_with_message_count': list(topics),
        'compression_format': compression_format,
        'compression_mode': compression_mode,
        'relative_file_paths': [relative_file],
        'files': [{
            'path': relative_file,
            'starting_time': {'nanoseconds_since_epoch': int(starting_time_ns)},
            'duration': {'nanoseconds': int(duration_ns_)},
            'message_count': int(message_count),
        }],
        'custom_data': dict(custom_data) if custom_data else None,
        'ros_distro': ros_distro,
    }


def serialized_metadata(meta: dict) -> str:
    """The ``serialized_metadata`` value of the MCAP ``rosbag2`` Metadata record."""
    return dump_yaml(meta)


def metadata_yaml_text(meta: dict) -> str:
    """The content of ``metadata.yaml`` (MetadataIO::write_metadata)."""
    return dump_yaml({'rosbag2_bagfile_information': meta}) + '\n'


def read_metadata_yaml(path: str) -> dict:
    """The ``rosbag2_bagfile_information`` node of a metadata.yaml."""
    import yaml

    with open(path, encoding='utf-8') as f:
        doc = yaml.safe_load(f)
    if not isinstance(doc, dict) or 'rosbag2_bagfile_information' not in doc:
        raise ValueError('not a rosbag2 metadata.yaml (no rosbag2_bagfile_information)')
    return doc['rosbag2_bagfile_information']
