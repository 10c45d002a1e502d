"""Read rosbag2 MCAP bags in plain Python (no rclpy): raw CDR or decoded with mcap_ros2.

A bag is a directory with ``metadata.yaml`` and its ``.mcap`` file(s), as rosbag2 writes it, or
a single ``.mcap`` file. The MCAP file is read record by record from its start, so a recording
cut off by a crash (no summary, no footer) is read up to its last complete chunk, with a
warning. A missing, empty or corrupt file (bad magic, bad CRC, garbage record) raises
:class:`BagError` naming the file and the cause, as does a file truncated before any message.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
import logging
import os
import sys
from typing import TextIO
import warnings

from birotor_tools import bag_format

_LOG = logging.getLogger('birotor_tools.bag_reader')


class BagError(Exception):
    """A bag cannot be read: ``path`` names the file (or directory), ``cause`` says why."""

    def __init__(self, path: str, cause: str):
        super().__init__(f'{path}: {cause}')
        self.path = str(path)
        self.cause = cause


class TruncatedBagWarning(UserWarning):
    """The MCAP file ends early (a crash or a kill): read up to its last complete chunk."""


@dataclass
class TopicInfo:
    """A topic of a bag: name, type, serialization format, QoS, message count."""

    name: str
    type: str
    serialization_format: str = bag_format.MESSAGE_ENCODING
    offered_qos_profiles: list[dict] = field(default_factory=list)
    type_description_hash: str = ''
    message_count: int = 0


@dataclass
class RawMessage:
    """One message as stored: topic, log time (ns) and CDR bytes."""

    topic: str
    type: str
    log_time: int
    publish_time: int
    sequence: int
    data: bytes


def resolve_mcap_files(path: str) -> tuple[list[str], dict | None]:
    """(mcap files, metadata or None) for a bag directory or a .mcap file."""
    path = os.fspath(path)
    if not os.path.exists(path):
        raise BagError(path, 'no such file or directory')
    if os.path.isdir(path):
        meta_path = os.path.join(path, bag_format.METADATA_FILE)
        meta = None
        files: list[str] = []
        if os.path.isfile(meta_path):
            try:
                meta = bag_format.read_metadata_yaml(meta_path)
                rel = meta.get('relative_file_paths') or []
                files = [os.path.join(path, os.path.basename(str(r))) for r in rel]
            except Exception as exc:
                warnings.warn(f'{meta_path}: unreadable metadata.yaml ({exc}); '
                              'reading the .mcap files of the directory', stacklevel=2)
                meta = None
        if not files or not all(os.path.isfile(f) for f in files):
            files = sorted(os.path.join(path, f) for f in os.listdir(path) if f.endswith('.mcap'))
        if not files:
            raise BagError(path, 'no .mcap file in this bag directory')
        return files, meta
    return [path], None


class _McapFile:
    """One MCAP file read sequentially; remembers schemas/channels/statistics it saw."""

    def __init__(self, path: str):
        self.path = path
        try:
            size = os.path.getsize(path)
        except OSError as exc:
            raise BagError(path, f'cannot open: {exc.strerror or exc}') from None
        if size == 0:
            raise BagError(path, 'empty file (not an MCAP file)')
        try:
            with open(path, 'rb') as f:
                magic = f.read(8)
        except OSError as exc:
            raise BagError(path, f'cannot open: {exc.strerror or exc}') from None
        if magic != b'\x89MCAP0\r\n':
            if len(magic) < 8 and b'\x89MCAP0\r\n'.startswith(magic):
                raise BagError(path, 'truncated before the MCAP header')
            raise BagError(path, 'not an MCAP file (bad magic)')
        self.size = size
        self.header = None
        self.schemas: dict[int, object] = {}
        self.channels: dict[int, object] = {}
        self.metadata: dict[str, dict] = {}
        self.statistics = None
        self.truncated = False
        self.complete = False

    def records(self) -> Iterator[object]:
        """All records in file order; tolerant of a truncated end."""
        from mcap.exceptions import EndOfFile, McapError
        from mcap.records import Channel, Footer, Header, Metadata, Schema, Statistics
        from mcap.stream_reader import StreamReader

        self.truncated = False
        try:
            f = open(self.path, 'rb')
        except OSError as exc:
            raise BagError(self.path, f'cannot open: {exc.strerror or exc}') from None
        with f:
            reader = StreamReader(f, validate_crcs=True, record_size_limit=2 * 2**30)
            it = iter(reader.records)
            while True:
                try:
                    record = next(it)
                except StopIteration:
                    break
                except EndOfFile:
                    self.truncated = True
                    break
                except (McapError, ValueError, OSError, MemoryError) as exc:
                    # an unfinished record at the end of a killed recording reads as garbage
                    # only if its length field was cut; anything else is corruption
                    raise BagError(self.path, f'corrupt MCAP file: {exc}') from None
                except Exception as exc:  # struct.error, zstd/lz4 errors...
                    if f.tell() >= self.size:
                        self.truncated = True
                        break
                    raise BagError(self.path,
                                   f'corrupt MCAP file: {type(exc).__name__}: {exc}') from None
                if isinstance(record, Header):
                    self.header = record
                elif isinstance(record, Schema):
                    self.schemas[record.id] = record
                elif isinstance(record, Channel):
                    self.channels[record.id] = record
                elif isinstance(record, Metadata):
                    self.metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Statistics):
                    self.statistics = record
                elif isinstance(record, Footer):
                    self.complete = True
                yield record
        if self.header is None:
            raise BagError(self.path, 'truncated before the MCAP header record')
        if self.header.profile not in ('ros2', ''):
            _LOG.warning('%s: MCAP profile is %r, not ros2', self.path, self.header.profile)


class BagReader:
    """Reader for a rosbag2 MCAP bag (directory or .mcap file).

    ``topics()`` gives the topics with type, recorded QoS and type hash; ``iter_raw()`` yields
    :class:`RawMessage` (CDR bytes) in file order; ``iter_messages()`` yields
    ``(topic, type, log_time_ns, decoded)`` with mcap_ros2's decoder and the bag's own schemas.
    ``truncated`` tells after a pass whether a file ended early (a warning is issued then).
    """

    def __init__(self, path: str):
        self.path = os.fspath(path)
        self.files, self.metadata = resolve_mcap_files(self.path)
        self._mcaps = [_McapFile(f) for f in self.files]
        self._topics: dict[str, TopicInfo] | None = None
        self.truncated = False
        self.message_count = 0

    # ---------------------------------------------------------------- discovery of contents
    def _scan(self) -> None:
        topics: dict[str, TopicInfo] = {}
        counts: dict[str, int] = {}
        total = 0
        from mcap.records import Message

        for mf in self._mcaps:
            for record in mf.records():
                if isinstance(record, Message):
                    ch = mf.channels.get(record.channel_id)
                    if ch is not None:
                        counts[ch.topic] = counts.get(ch.topic, 0) + 1
                        total += 1
            for ch in mf.channels.values():
                if ch.topic in topics:
                    continue
                schema = mf.schemas.get(ch.schema_id)
                md = dict(ch.metadata)
                try:
                    qos = bag_format.parse_qos_profiles(md.get('offered_qos_profiles', ''))
                except Exception:
                    qos = []
                topics[ch.topic] = TopicInfo(
                    name=ch.topic, type=schema.name if schema else '',
                    serialization_format=ch.message_encoding, offered_qos_profiles=qos,
                    type_description_hash=md.get('topic_type_hash', ''))
            self._note_truncation(mf)
        for name, info in topics.items():
            info.message_count = counts.get(name, 0)
        self._topics = topics
        self.message_count = total
        if total == 0 and self.truncated:
            raise BagError(self.files[0] if len(self.files) == 1 else self.path,
                           'truncated before the first complete chunk: no message is readable')

    def _note_truncation(self, mf: _McapFile) -> None:
        if mf.truncated and not self.truncated:
            self.truncated = True
            warnings.warn(f'{mf.path}: file is truncated (recording cut off?); '
                          'read up to its last complete chunk', TruncatedBagWarning,
                          stacklevel=3)

    def topics(self) -> dict[str, TopicInfo]:
        """The bag's topics by name."""
        if self._topics is None:
            self._scan()
        return dict(self._topics)

    def schema_texts(self) -> dict[str, tuple[str, str]]:
        """{type name: (schema encoding, schema text)} of the schemas read so far."""
        if self._topics is None:
            self._scan()
        return {schema.name: (schema.encoding, bytes(schema.data).decode('utf-8', 'replace'))
                for mf in self._mcaps for schema in mf.schemas.values()}

    def rosbag2_metadata(self) -> dict | None:
        """The BagMetadata from the last ``rosbag2`` MCAP metadata record (or metadata.yaml)."""
        import yaml

        if self._topics is None:
            self._scan()
        for mf in self._mcaps:
            rec = mf.metadata.get(bag_format.METADATA_RECORD_NAME)
            if rec and rec.get(bag_format.METADATA_RECORD_KEY):
                return yaml.safe_load(rec[bag_format.METADATA_RECORD_KEY])
        return self.metadata

    # ------------------------------------------------------------------- message iteration
    def iter_raw(self, topics: Iterable[str] | None = None) -> Iterator[RawMessage]:
        """The stored messages in log-time order, of ``topics`` only when given."""
        n = 0
        for _index, mf, ch, record in self._records(topics):
            schema = mf.schemas.get(ch.schema_id)
            n += 1
            yield RawMessage(ch.topic, schema.name if schema else '', record.log_time,
                             record.publish_time, record.sequence, bytes(record.data))
        if n == 0 and self.truncated and self._topics is None:
            raise BagError(self.files[0] if len(self.files) == 1 else self.path,
                           'truncated before the first complete chunk: no message is readable')

    def iter_messages(self, topics: Iterable[str] | None = None
                      ) -> Iterator[tuple[str, str, int, object]]:
        """(topic, type, log_time_ns, decoded message) with mcap_ros2's CDR decoder."""
        from mcap_ros2.decoder import DecoderFactory

        factory = DecoderFactory()
        decoders: dict[tuple[int, int], object] = {}
        for index, mf, ch, record in self._records(topics):
            key = (index, ch.id)
            decoder = decoders.get(key)
            schema = mf.schemas.get(ch.schema_id)
            if decoder is None:
                try:
                    decoder = factory.decoder_for(ch.message_encoding, schema)
                except Exception as exc:
                    raise BagError(mf.path, f'cannot parse the schema of {ch.topic} '
                                            f'({schema.name if schema else "?"}): {exc}'
                                   ) from None
                if decoder is None:
                    raise BagError(mf.path, f'no decoder for {ch.topic} '
                                            f'(encoding {ch.message_encoding!r})')
                decoders[key] = decoder
            try:
                decoded = decoder(record.data)
            except Exception as exc:
                raise BagError(mf.path, f'cannot decode a message on {ch.topic} at '
                                        f'log time {record.log_time}: {exc}') from None
            yield ch.topic, schema.name, record.log_time, decoded

    def _records(self, topics: Iterable[str] | None) -> Iterator[tuple]:
        """(file index, file, channel, Message record) of every message on ``topics`` (all
        when None), file by file in log-time order; a file's truncation is noted after it."""
        from mcap.records import Message

        wanted = None if topics is None else {_abs(t) for t in topics}
        for index, mf in enumerate(self._mcaps):
            for record in mf.records():
                if not isinstance(record, Message):
                    continue
                ch = mf.channels.get(record.channel_id)
                if ch is None or (wanted is not None and ch.topic not in wanted):
                    continue
                yield index, mf, ch, record
            self._note_truncation(mf)


def _abs(topic: str) -> str:
    return topic if topic.startswith('/') else '/' + topic


def cli_warnings(prog: str) -> None:
    """Print warnings (e.g. a truncated bag) as one plain line on stderr (for the CLIs)."""
    def show(message: Warning | str, category: type[Warning], filename: str, lineno: int,
             file: TextIO | None = None, line: str | None = None) -> None:
        print(f'{prog}: warning: {message}', file=sys.stderr)

    warnings.showwarning = show


def open_bag(path: str) -> BagReader:
    """A :class:`BagReader` whose contents were scanned (raises BagError early)."""
    reader = BagReader(path)
    reader.topics()
    return reader
