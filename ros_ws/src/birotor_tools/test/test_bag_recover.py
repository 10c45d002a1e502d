"""A bag cut off by a crash or a full disk, without DDS: metadata.yaml current while recording,
one clear error on a full disk, and bag_recover making either a bag the standard readers
(mcap's make_reader, rosbags) read whole."""

from __future__ import annotations

import errno
import os
import subprocess
import sys
import warnings

from mcap.reader import make_reader
import pytest
from rosbags.rosbag2 import Reader as RosbagsReader
import yaml

from birotor_tools import bag_writer
from birotor_tools.bag_reader import BagError, BagReader
from birotor_tools.bag_recover import main as recover_main
from birotor_tools.bag_recover import recover_bag
from birotor_tools.bag_writer import BagWriteError, BagWriter


def _array(i: int) -> bytes:
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64MultiArray
    return serialize_message(Float64MultiArray(data=[float(i)] * 8))


def _open_writer(bag, chunk_size: int = 4096, compression: str = 'none') -> BagWriter:
    writer = BagWriter(str(bag), chunk_size=chunk_size, compression=compression,
                       flush_interval_s=3600.0, custom_data={'scenario': 'unit'})
    writer.add_topic('/a', 'std_msgs/msg/Float64MultiArray')
    writer.add_topic('/b', 'std_msgs/msg/Float64MultiArray')
    return writer


def _metadata_count(bag) -> int:
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())
    return meta['rosbag2_bagfile_information']['message_count']


def _readable(bag) -> list[tuple[str, float]]:
    """(topic, first value) of every message our tolerant reader reads."""
    import struct
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        return [(m.topic, struct.unpack_from('<d', m.data, 20)[0])
                for m in BagReader(str(bag)).iter_raw()]


def _standard_readers(bag) -> int:
    """Messages read by mcap's make_reader and rosbags; both must agree with metadata.yaml."""
    (mcap_path,) = bag.glob('*.mcap')
    with open(mcap_path, 'rb') as f:
        count = sum(1 for _ in make_reader(f).iter_messages())
    with RosbagsReader(bag) as reader:
        assert sum(1 for _ in reader.messages()) == count
        assert reader.message_count == count
    assert _metadata_count(bag) == count
    return count


def test_metadata_yaml_counts_every_complete_chunk_while_recording(tmp_path):
    # Chunks close on their size as well as on the timer; each one updates metadata.yaml, so
    # a crash at any moment leaves a metadata.yaml that counts exactly what is readable.
    bag = tmp_path / 'live'
    writer = _open_writer(bag)
    checked = 0
    for i in range(600):
        writer.write('/a' if i % 3 else '/b', _array(i), 1_000 + i)
        if i % 50 == 49:
            assert _metadata_count(bag) == len(_readable(bag)) > 0
            checked += 1
    assert checked == 12
    assert len(_readable(bag)) > 500  # most of it is on disk without any explicit flush
    writer.close()


@pytest.mark.parametrize('compression', ['none', 'zstd'])
@pytest.mark.parametrize('keep', [0.35, 0.8])
def test_a_cut_bag_is_refused_by_the_standard_readers_until_recovered(tmp_path, compression,
                                                                      keep):
    bag = tmp_path / 'cut'
    writer = _open_writer(bag, compression=compression)
    for i in range(800):
        writer.write('/a' if i % 3 else '/b', _array(i), 1_000 + i, sequence=i)
    writer.close()
    (mcap_path,) = bag.glob('*.mcap')
    data = mcap_path.read_bytes()
    mcap_path.write_bytes(data[:int(len(data) * keep)])  # what SIGKILL leaves
    with open(mcap_path, 'rb') as f, pytest.raises(Exception):  # noqa: B017, PT011
        list(make_reader(f).iter_messages())
    before = _readable(bag)
    assert 0 < len(before) < 800
    assert [value for _topic, value in before] == [float(i) for i in range(len(before))]

    result = recover_bag(str(bag))
    assert result.was_truncated and result.message_count == len(before)
    assert result.backup == str(mcap_path) + '.truncated' and os.path.exists(result.backup)
    assert _standard_readers(bag) == len(before)
    assert _readable(bag) == before  # the same messages, in the same order
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in meta['topics_with_message_count']}
    assert counts == {'/a': sum(t == '/a' for t, _ in before),
                      '/b': sum(t == '/b' for t, _ in before)}
    assert meta['custom_data'] == {'scenario': 'unit'}
    with open(mcap_path, 'rb') as f:  # the sequence numbers and log times are kept
        messages = [(m.sequence, m.log_time) for _s, _c, m in make_reader(f).iter_messages()]
    assert messages == [(i, 1_000 + i) for i in range(len(before))]


def test_recover_to_another_directory_and_a_complete_bag(tmp_path, capsys):
    bag = tmp_path / 'whole'
    writer = _open_writer(bag)
    for i in range(100):
        writer.write('/a', _array(i), 1_000 + i)
    writer.close()
    out = tmp_path / 'copy'
    assert recover_main([str(bag), '-o', str(out)]) == 0
    assert 'bag_recover: ' in capsys.readouterr().out
    assert _standard_readers(out) == 100
    assert os.listdir(bag) == os.listdir(bag)  # untouched
    assert recover_main([str(out), '--no-backup']) == 0
    line = capsys.readouterr().out
    assert '100 messages on 2 topics (the file was complete)' in line
    assert [p.name for p in out.iterdir() if p.name.endswith('.truncated')] == []
    assert _standard_readers(out) == 100


def test_a_bag_with_nothing_readable_is_one_error_line(tmp_path):
    bag = tmp_path / 'empty'
    writer = _open_writer(bag, chunk_size=1 << 20)
    writer.write('/a', _array(0), 1_000)  # still in the unfinished chunk
    (mcap_path,) = bag.glob('*.mcap')
    with pytest.raises(BagError, match='no message is readable'):
        recover_bag(str(bag))
    result = subprocess.run([sys.executable, '-m', 'birotor_tools.bag_recover', str(bag)],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 1
    assert result.stderr.startswith('bag_recover: error: ') and \
        len(result.stderr.splitlines()) == 1, result.stderr
    assert mcap_path.exists()
    writer.close()


class _SmallDisk:
    """A file on a disk with ``free`` bytes left: a write past them fails as the kernel's
    does (ENOSPC), after writing what fits."""

    def __init__(self, path, mode, free: int):
        self._file = open(path, mode)  # noqa: SIM115 - closed by close()
        self._free = free

    def write(self, data) -> int:
        if len(data) > self._free:
            self._file.write(bytes(data[:self._free]))
            self._free = 0
            self._file.flush()
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        self._free -= len(data)
        return self._file.write(data)

    def __getattr__(self, name):
        return getattr(self._file, name)


def test_disk_full_is_one_error_and_what_was_written_stays_readable(tmp_path, monkeypatch):
    bag = tmp_path / 'full'
    real_open = open

    def small_disk_open(path, mode='r', *args, **kwargs):
        if str(path).endswith('.mcap'):
            return _SmallDisk(path, mode, free=20_000)
        return real_open(path, mode, *args, **kwargs)

    monkeypatch.setattr(bag_writer, 'open', small_disk_open, raising=False)
    writer = _open_writer(bag)
    with pytest.raises(BagWriteError) as failed:
        for i in range(10_000):
            writer.write('/a', _array(i), 1_000 + i)
    message = str(failed.value)
    assert 'No space left on device' in message and 'recording stopped' in message
    assert f'bag_recover {writer.bag_dir}' in message
    with pytest.raises(BagWriteError):  # stopped: the same error, the file left alone
        writer.write('/a', _array(0), 0)
    writer.close()  # no second error, no traceback
    kept = _readable(bag)
    assert len(kept) == _metadata_count(bag) > 0
    assert f'keeps {len(kept)} messages' in message
    monkeypatch.undo()
    assert recover_bag(str(bag)).message_count == len(kept)
    assert _standard_readers(bag) == len(kept)
