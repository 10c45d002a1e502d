"""Rewrite a bag cut off by a crash into a complete one, as ``mcap recover`` and ``ros2 bag
reindex`` do. Plain Python (no rclpy).

    ros2 run birotor_tools bag_recover BAG [-o OUT] [--no-backup]

A recorder killed with SIGKILL (or stopped by a full disk) leaves an MCAP file without its
summary and footer, often with half a chunk at its end: mcap's standard reader and rosbags
refuse it (``RecordLengthLimitExceeded``, "File end magic is invalid"). This reads every
message up to the last complete chunk, in file order, with the bag's own schemas, channels,
QoS and type hashes, and writes them to a complete file (summary, chunk indexes, statistics,
the ``rosbag2`` metadata record) with a metadata.yaml that counts them. A complete bag is
rewritten the same way (its metadata.yaml refreshed).

In place (the default), the original file is kept beside the new one as
``<file>.mcap.truncated`` (``--no-backup``: removed) and metadata.yaml is replaced; with
``-o OUT`` a new bag directory is written and the original is left alone. Attachments and
metadata records other than rosbag2's are not copied. Exit codes: 0 recovered, 1 the bag has
no readable message (or cannot be written), 2 bad arguments.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
import os
import shutil
import sys
import tempfile
import warnings

from birotor_tools import bag_format
from birotor_tools.bag_reader import BagError, BagReader, TruncatedBagWarning, cli_warnings
from birotor_tools.bag_writer import BagWriter


@dataclass(frozen=True)
class Recovery:
    """What ``recover_bag`` wrote: the bag directory, its messages and topics, whether the
    input ended early, and where the original file went (None: not kept / not moved)."""

    bag_dir: str
    message_count: int
    topic_count: int
    was_truncated: bool
    backup: str | None


class _CopiedDefinitions:
    """The schema texts of the bag being recovered (BagWriter's definition source)."""

    def __init__(self, schemas: dict[str, tuple[str, str]]) -> None:
        self._schemas = schemas

    def get_full_text(self, type_name: str) -> tuple[str, str]:
        return self._schemas.get(type_name, ('unknown', ''))


def _chunk_compression(path: str) -> str:
    """The compression of the file's first chunk ('none' when there is no chunk)."""
    from mcap.records import Chunk
    from mcap.stream_reader import StreamReader
    try:
        with open(path, 'rb') as f:
            for record in StreamReader(f, emit_chunks=True, validate_crcs=False).records:
                if isinstance(record, Chunk):
                    return record.compression or 'none'
    except Exception:  # noqa: BLE001 - the end of a cut file; the messages say the rest
        pass
    return 'none'


def recover_bag(path: str, output: str | None = None, keep_backup: bool = True) -> Recovery:
    """Rewrite the bag at ``path`` (a bag directory) complete; see the module docstring.

    Raises BagError when nothing is readable or the bag cannot be written.
    """
    source = os.path.abspath(os.fspath(path))
    if not os.path.isdir(source):
        raise BagError(source, 'not a bag directory (expected the directory with '
                               'metadata.yaml and the .mcap file)')
    reader = BagReader(source)
    if len(reader.files) != 1:
        raise BagError(source, f'{len(reader.files)} .mcap files: one per bag is supported')
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always', TruncatedBagWarning)
        topics = reader.topics()  # raises BagError when no message is readable
        old_meta = reader.rosbag2_metadata() or {}
        schemas = reader.schema_texts()
        target = os.path.abspath(output) if output else source
        if output and os.path.exists(target) and os.listdir(target):
            raise BagError(target, 'output folder already exists and is not empty')
        staging_root = tempfile.mkdtemp(prefix='.recover-', dir=os.path.dirname(target))
        try:
            staged = os.path.join(staging_root, os.path.basename(target))
            writer = BagWriter(
                staged, compression=_chunk_compression(reader.files[0]),
                definitions=_CopiedDefinitions(schemas), write_stats=False,
                custom_data=old_meta.get('custom_data') or {},
                ros_distro=old_meta.get('ros_distro') or None)
            with writer:
                for name, info in topics.items():
                    writer.add_topic(name, info.type, info.offered_qos_profiles,
                                     info.type_description_hash)
                for message in reader.iter_raw():
                    writer.write(message.topic, message.data, message.log_time,
                                 message.publish_time, message.sequence)
            count = writer.message_count
            truncated = reader.truncated or any(
                issubclass(w.category, TruncatedBagWarning) for w in caught)
            backup = _install(staged, target, None if output else reader.files[0],
                              keep_backup)
        finally:
            shutil.rmtree(staging_root, ignore_errors=True)
    return Recovery(target, count, len(topics), truncated, backup)


def _install(staged: str, target: str, replaced: str | None, keep_backup: bool) -> str | None:
    """Move the staged bag to ``target``; in place, the ``replaced`` .mcap file is kept
    (its path returned) or removed."""
    if replaced is None:
        os.makedirs(target, exist_ok=True)
        for name in os.listdir(staged):
            os.replace(os.path.join(staged, name), os.path.join(target, name))
        return None
    (mcap_name,) = [n for n in os.listdir(staged) if n.endswith('.mcap')]
    backup = None
    if keep_backup:
        backup = replaced + '.truncated'
        os.replace(replaced, backup)
    else:
        os.remove(replaced)
    os.replace(os.path.join(staged, mcap_name), os.path.join(target, mcap_name))
    os.replace(os.path.join(staged, bag_format.METADATA_FILE),
               os.path.join(target, bag_format.METADATA_FILE))
    return backup


def main(argv: list[str] | None = None) -> int:
    """``ros2 run birotor_tools bag_recover``: rebuild a bag's index and metadata; exit code."""
    parser = argparse.ArgumentParser(prog='bag_recover', description=__doc__.split('\n\n')[0])
    parser.add_argument('bag', help='the bag directory (metadata.yaml and its .mcap file)')
    parser.add_argument('-o', '--output', default=None,
                        help='write a new bag directory here instead (the original is kept)')
    parser.add_argument('--no-backup', action='store_true',
                        help='in place: remove the original file instead of keeping it as '
                             '<file>.mcap.truncated')
    args = parser.parse_args(argv)
    cli_warnings('bag_recover')
    try:
        result = recover_bag(args.bag, args.output, keep_backup=not args.no_backup)
    except (BagError, OSError) as error:
        print(f'bag_recover: error: {error}', file=sys.stderr)
        return 1
    how = ('the file was cut off: every message up to its last complete chunk'
           if result.was_truncated else 'the file was complete')
    kept = f'; the original is kept as {result.backup}' if result.backup else ''
    print(f'bag_recover: {result.bag_dir}: {result.message_count} messages on '
          f'{result.topic_count} topics ({how}), metadata.yaml rewritten{kept}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
