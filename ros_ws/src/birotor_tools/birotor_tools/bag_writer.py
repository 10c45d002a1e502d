"""Write rosbag2 (Jazzy) MCAP bags in plain Python (no rclpy): the core of the recorder.

Layout (as ``ros2 bag record -s mcap -o DIR`` on Jazzy)::

    DIR/
      DIR_0.mcap            profile ros2, chunked, optional zstd/lz4 chunk compression
      metadata.yaml         rosbag2_bagfile_information, version 9
      recording_stats.json  (ours; rosbag2 ignores it) written at close: per topic
                            {type, received, written, sequence_gaps, sequence_tracked}
                            and received_total, written_total, lost_total (received but
                            not written), sequence_gaps_total (lost before the recorder,
                            seen as gaps in a single publisher's sequence numbers),
                            message_count, starting_time_ns, duration_ns, closed_cleanly

Crash safety: the current chunk is closed and flushed to the OS every ``flush_interval_s``
and whenever it reaches ``chunk_size`` (the writer closes every chunk itself, so no chunk
reaches the file unannounced), and ``metadata.yaml`` is rewritten (atomically) after each
flush with the counts of what has been flushed: a recording killed with SIGKILL is a bag up to
its last complete chunk, and metadata.yaml counts exactly the messages of those chunks. Our
reader reads such a bag; the standard readers (mcap's, rosbags) refuse a file without its
summary and footer, which ``bag_recover`` writes (as ``mcap recover`` does).

A write that fails (disk full, I/O error) stops the bag: :class:`BagWriteError` names the bag
and the cause once, every later write raises it again without touching the file, and the file
keeps what was written up to its last complete chunk (``bag_recover`` makes it complete).
"""

from __future__ import annotations

from collections.abc import Iterator
import contextlib
from dataclasses import dataclass
import json
import os
import threading
import time

from birotor_tools import bag_format
from birotor_tools.bag_reader import BagError

try:
    from importlib.metadata import version as _dist_version

    _MCAP_VERSION = _dist_version('mcap')
except Exception:  # pragma: no cover
    _MCAP_VERSION = '?'

LIBRARY = f'birotor_tools 0.1.0 (rosbag2 jazzy layout; mcap-python {_MCAP_VERSION})'
DEFAULT_CHUNK_SIZE = 768 * 1024  # libmcap's default chunk size, as rosbag2 uses it
# Bytes of an MCAP message record besides its data (opcode, length, channel, sequence, times).
_MESSAGE_RECORD_OVERHEAD = 31


class BagWriteError(BagError):
    """Writing the bag failed (disk full, I/O error): the recording cannot go on."""


@dataclass
class TopicRecord:
    """What the writer counts of one topic (received, written)."""

    name: str
    type: str
    qos_profiles: list[dict]
    type_hash: str
    channel_id: int
    received: int = 0
    written: int = 0
    flushed: int = 0
    # messages lost before the recorder (gaps in the publisher's sequence numbers); None when
    # it cannot tell (several publishers on the topic, or not a recorder)
    sequence_gaps: int | None = None


def default_bag_name() -> str:
    """rosbag2's default output name: rosbag2_YYYY_MM_DD-HH_MM_SS."""
    return time.strftime('rosbag2_%Y_%m_%d-%H_%M_%S')


class BagWriter:
    """One rosbag2 bag directory with one MCAP file.

    ``add_topic`` registers a topic (schema once per type, one channel per topic);
    ``write`` stores one serialized (CDR) message; ``close`` writes the final ``rosbag2``
    metadata record, the MCAP summary (statistics, chunk and metadata indexes), metadata.yaml
    and recording_stats.json. Thread safe.
    """

    def __init__(self, bag_dir: str, *, compression: str = 'none',
                 chunk_size: int = DEFAULT_CHUNK_SIZE, flush_interval_s: float = 1.0,
                 custom_data: dict | None = None, ros_distro: str | None = None,
                 definitions: bag_format.MessageDefinitionSource | None = None,
                 allow_existing_dir: bool = False, write_stats: bool = True):
        from mcap.writer import CompressionType, Writer

        comp = {'none': CompressionType.NONE, '': CompressionType.NONE,
                'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4}.get(
                    str(compression).lower())
        if comp is None:
            raise ValueError(f'compression must be none, zstd or lz4, not {compression!r}')
        self.compression = 'none' if comp == CompressionType.NONE else str(compression).lower()
        self.bag_dir = os.path.abspath(os.fspath(bag_dir).rstrip('/') or '/')
        name = os.path.basename(self.bag_dir)
        if os.path.exists(self.bag_dir):
            if not os.path.isdir(self.bag_dir):
                raise BagError(self.bag_dir, 'output path exists and is not a directory')
            if os.listdir(self.bag_dir) and not allow_existing_dir:
                raise BagError(self.bag_dir, 'output folder already exists and is not empty '
                                             '(rosbag2 refuses too); choose another output')
        try:
            os.makedirs(self.bag_dir, exist_ok=True)
        except OSError as exc:
            raise BagError(self.bag_dir, f'cannot create the bag directory: {exc}') from None
        self.relative_file = f'{name}_0.mcap'
        self.mcap_path = os.path.join(self.bag_dir, self.relative_file)
        self.metadata_path = os.path.join(self.bag_dir, bag_format.METADATA_FILE)
        self.stats_path = os.path.join(self.bag_dir, bag_format.STATS_FILE)
        self.custom_data = dict(custom_data or {})
        self.ros_distro = ros_distro if ros_distro is not None else os.environ.get(
            'ROS_DISTRO', 'jazzy')
        self.flush_interval_s = float(flush_interval_s)
        self._definitions = definitions or bag_format.MessageDefinitionSource()
        self._lock = threading.RLock()
        self.chunk_size = int(chunk_size)
        self.write_stats = write_stats
        self._chunk_bytes = 0  # message bytes in the chunk being built
        #: The BagWriteError that stopped the bag, or None.
        self.failure: BagWriteError | None = None
        self._file = open(self.mcap_path, 'wb')  # noqa: SIM115 - closed by close()
        # The chunks are closed here (flush), never by mcap's writer on its own: each close
        # is then followed by metadata.yaml's counts.
        self._writer = Writer(self._file, chunk_size=2 ** 62, compression=comp)
        self._writer.start(profile=bag_format.MCAP_PROFILE, library=LIBRARY)
        self._schemas: dict[str, int] = {}
        self.topics: dict[str, TopicRecord] = {}
        self.message_count = 0
        self.start_ns: int | None = None
        self.end_ns: int | None = None
        self._flushed_count = 0
        self._flushed_start: int | None = None
        self._flushed_end: int | None = None
        self._last_flush = time.monotonic()
        self.closed = False
        self.started_wall = time.time()
        # rosbag2's SequentialWriter::open -> storage->update_metadata(initial metadata)
        self._writer.add_metadata(bag_format.METADATA_RECORD_NAME, {
            bag_format.METADATA_RECORD_KEY: bag_format.serialized_metadata(
                self._metadata(flushed_only=False, initial=True))})
        self._file.flush()  # the header on disk at once: a file killed now is still MCAP
        self._write_metadata_file()

    # -------------------------------------------------------------------------------- topics
    def add_topic(self, name: str, type_name: str, qos_profiles: list[dict] | None = None,
                  type_hash: str = '') -> TopicRecord:
        """Register a topic (idempotent). ``qos_profiles`` as :func:`bag_format.qos_dict`."""
        with self._lock:
            if name in self.topics:
                return self.topics[name]
            schema_id = self._schemas.get(type_name)
            if schema_id is None:
                encoding, text = self._definitions.get_full_text(type_name)
                # as rosbag2: encoding 'unknown' and no text when no definition is installed
                schema_id = self._writer.register_schema(
                    name=type_name, encoding=encoding, data=text.encode('utf-8'))
                self._schemas[type_name] = schema_id
            profiles = list(qos_profiles or [])
            channel_id = self._writer.register_channel(
                topic=name, message_encoding=bag_format.MESSAGE_ENCODING, schema_id=schema_id,
                metadata={'offered_qos_profiles': bag_format.serialize_qos_profiles(profiles),
                          'topic_type_hash': type_hash})
            rec = TopicRecord(name, type_name, profiles, type_hash, channel_id)
            self.topics[name] = rec
            return rec

    # ------------------------------------------------------------------------------ messages
    def note_received(self, topic: str) -> None:
        """Count a message received on topic (written or not)."""
        with self._lock:
            self.topics[topic].received += 1

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None,
              sequence: int | None = None, received: bool = True) -> None:
        """Store one message. ``received`` counts it as received as well."""
        with self._lock:
            if self.failure is not None:
                raise self.failure
            if self.closed:
                raise BagError(self.mcap_path, 'write after close')
            rec = self.topics[topic]
            if received:
                rec.received += 1
            log_time_ns = max(0, int(log_time_ns))
            if publish_time_ns is None or publish_time_ns < 0:
                publish_time_ns = log_time_ns
            if sequence is None:
                sequence = rec.written + 1
            with self._failing_on_os_errors():
                self._writer.add_message(channel_id=rec.channel_id, log_time=log_time_ns,
                                         data=data, publish_time=int(publish_time_ns),
                                         sequence=int(sequence) & 0xFFFFFFFF)
            rec.written += 1
            self.message_count += 1
            self.start_ns = log_time_ns if self.start_ns is None else min(self.start_ns,
                                                                          log_time_ns)
            self.end_ns = log_time_ns if self.end_ns is None else max(self.end_ns, log_time_ns)
            self._chunk_bytes += len(data) + _MESSAGE_RECORD_OVERHEAD
            if self._chunk_bytes >= self.chunk_size:
                self.flush()

    @contextlib.contextmanager
    def _failing_on_os_errors(self) -> Iterator[None]:
        """An OSError in the block stops the bag with one BagWriteError (raised)."""
        try:
            yield
        except OSError as exc:
            why = exc.strerror or str(exc)
            self.failure = BagWriteError(
                self.bag_dir, f'cannot write ({why}): recording stopped; the bag keeps '
                f'{self._flushed_count} messages up to its last complete chunk (ros2 run '
                f'birotor_tools bag_recover {self.bag_dir} makes it a complete bag)')
            raise self.failure from None

    def maybe_flush(self) -> bool:
        """Flush if ``flush_interval_s`` has passed since the last flush."""
        if time.monotonic() - self._last_flush >= self.flush_interval_s:
            self.flush()
            return True
        return False

    def flush(self) -> None:
        """Close the current chunk, push it to the OS and refresh metadata.yaml."""
        with self._lock:
            if self.closed:
                return
            if self.failure is not None:
                raise self.failure
            with self._failing_on_os_errors():
                self._writer.flush()
            self._chunk_bytes = 0
            self._last_flush = time.monotonic()
            self._flushed_count = self.message_count
            self._flushed_start, self._flushed_end = self.start_ns, self.end_ns
            for rec in self.topics.values():
                rec.flushed = rec.written
            with self._failing_on_os_errors():
                self._write_metadata_file()

    # ----------------------------------------------------------------------------- metadata
    def _metadata(self, flushed_only: bool, initial: bool = False) -> dict:
        if initial:
            start, duration, count = bag_format.TIME_MAX_NS, 0, 0
        else:
            if flushed_only:
                s, e, count = self._flushed_start, self._flushed_end, self._flushed_count
            else:
                s, e, count = self.start_ns, self.end_ns, self.message_count
            start = s if s is not None else 0
            duration = (e - s) if s is not None and e is not None else 0
        topics = [] if initial else [
            bag_format.topic_information(
                r.name, r.type, r.qos_profiles, r.type_hash,
                r.flushed if flushed_only else r.written)
            for r in self.topics.values()]
        return bag_format.bag_metadata(
            relative_file=self.relative_file, starting_time_ns=start, duration_ns_=duration,
            message_count=count, topics=topics, custom_data=self.custom_data,
            ros_distro=self.ros_distro)

    def _write_metadata_file(self, flushed_only: bool = True) -> None:
        text = bag_format.metadata_yaml_text(self._metadata(flushed_only=flushed_only))
        tmp = self.metadata_path + '.tmp'
        try:
            with open(tmp, 'w', encoding='utf-8') as f:
                f.write(text)
            os.replace(tmp, self.metadata_path)  # atomic: a reader sees the old or the new
        except OSError:
            with contextlib.suppress(OSError):
                os.remove(tmp)  # the previous metadata.yaml stays, true for fewer messages
            raise

    def stats(self) -> dict:
        """Per-topic and total received/written counts (also recording_stats.json)."""
        with self._lock:
            topics = {r.name: {'type': r.type, 'received': r.received, 'written': r.written,
                               'sequence_gaps': r.sequence_gaps or 0,
                               'sequence_tracked': r.sequence_gaps is not None}
                      for r in self.topics.values()}
            received = sum(t['received'] for t in topics.values())
            written = sum(t['written'] for t in topics.values())
            gaps = sum(t['sequence_gaps'] for t in topics.values())
            return {
                'bag': self.bag_dir,
                'mcap': self.mcap_path,
                'compression': self.compression,
                'received_total': received,
                'written_total': written,
                'lost_total': received - written,
                'sequence_gaps_total': gaps,
                'message_count': self.message_count,
                'starting_time_ns': self.start_ns or 0,
                'duration_ns': (self.end_ns - self.start_ns) if self.start_ns is not None else 0,
                'wall_duration_s': round(time.time() - self.started_wall, 3),
                'closed_cleanly': self.closed,
                'topics': topics,
            }

    def close(self) -> dict:
        """Finish the bag; returns :meth:`stats`. Idempotent.

        After a failed write (``failure``) the file is only closed, as it is: what it holds
        up to its last complete chunk is what metadata.yaml counts.
        """
        with self._lock:
            if self.closed:
                return self.stats()
            if self.failure is not None:
                with contextlib.suppress(OSError):
                    self._file.close()  # its buffer may not fit on the disk either
                self.closed = True
                return self.stats()
            final = self._metadata(flushed_only=False)
            try:
                with self._failing_on_os_errors():
                    self._writer.add_metadata(bag_format.METADATA_RECORD_NAME, {
                        bag_format.METADATA_RECORD_KEY: bag_format.serialized_metadata(final)})
                    self._writer.finish()
                    self._file.flush()
                    os.fsync(self._file.fileno())
                    self._file.close()
            except BagWriteError:
                with contextlib.suppress(OSError):
                    self._file.close()
                self.closed = True
                raise
            self.closed = True
            for rec in self.topics.values():
                rec.flushed = rec.written
            self._flushed_count = self.message_count
            self._flushed_start, self._flushed_end = self.start_ns, self.end_ns
            self._write_metadata_file(flushed_only=False)
            stats = self.stats()
            if self.write_stats:
                with open(self.stats_path, 'w', encoding='utf-8') as f:
                    json.dump(stats, f, indent=2, sort_keys=True)
                    f.write('\n')
            return stats

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
