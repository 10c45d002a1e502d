"""The rosbag2 (Jazzy) MCAP layout without DDS: schema text, QoS YAML, metadata, reading."""

import os
import shutil
import sys
import warnings

import pytest
import yaml

from birotor_tools import bag_format
from birotor_tools.bag_reader import BagError, BagReader, TruncatedBagWarning
from birotor_tools.bag_writer import BagWriter

PKG_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

SEP = '=' * 80 + '\n'


def _msg_text(pkg, name):
    from ament_index_python.packages import get_package_share_directory

    with open(os.path.join(get_package_share_directory(pkg), 'msg', name + '.msg'),
              newline='') as f:
        return f.read()


def test_odometry_schema_text_is_rosbag2s_layout():
    # rosbag2_cpp LocalMessageDefinitionSource::get_full_text: the root .msg text, then per
    # dependency (std::set: sorted; depth first; each type once) "\n" + 80 '=' + "\n" +
    # "MSG: <pkg>/<Type>\n" + its text. Odometry's dependencies, written out by hand:
    expected = (
        _msg_text('nav_msgs', 'Odometry')
        + '\n' + SEP + 'MSG: geometry_msgs/PoseWithCovariance\n'
        + _msg_text('geometry_msgs', 'PoseWithCovariance')
        + '\n' + SEP + 'MSG: geometry_msgs/Pose\n' + _msg_text('geometry_msgs', 'Pose')
        + '\n' + SEP + 'MSG: geometry_msgs/Point\n' + _msg_text('geometry_msgs', 'Point')
        + '\n' + SEP + 'MSG: geometry_msgs/Quaternion\n'
        + _msg_text('geometry_msgs', 'Quaternion')
        + '\n' + SEP + 'MSG: geometry_msgs/TwistWithCovariance\n'
        + _msg_text('geometry_msgs', 'TwistWithCovariance')
        + '\n' + SEP + 'MSG: geometry_msgs/Twist\n' + _msg_text('geometry_msgs', 'Twist')
        + '\n' + SEP + 'MSG: geometry_msgs/Vector3\n' + _msg_text('geometry_msgs', 'Vector3')
        + '\n' + SEP + 'MSG: std_msgs/Header\n' + _msg_text('std_msgs', 'Header')
        + '\n' + SEP + 'MSG: builtin_interfaces/Time\n'
        + _msg_text('builtin_interfaces', 'Time'))
    encoding, text = bag_format.MessageDefinitionSource().get_full_text('nav_msgs/msg/Odometry')
    assert encoding == 'ros2msg'
    assert text == expected


def test_project_message_schema_and_unknown_type():
    src = bag_format.MessageDefinitionSource()
    encoding, text = src.get_full_text('birotor_msgs/msg/ControllerState')
    assert encoding == 'ros2msg'
    assert text.startswith(_msg_text('birotor_msgs', 'ControllerState'))
    deps = [line[5:] for line in text.splitlines() if line.startswith('MSG: ')]
    assert deps == ['geometry_msgs/Vector3', 'std_msgs/Header', 'builtin_interfaces/Time']
    assert src.get_full_text('no_such_pkg/msg/Nothing') == ('unknown', '')


def test_qos_profiles_yaml_as_in_the_channel_metadata():
    profiles = [bag_format.qos_dict(history='unknown', depth=0, durability='transient_local'),
                bag_format.qos_dict(history=1, depth=10, reliability=2, durability=2,
                                    deadline_ns=1_500_000_000)]
    # YAML::Dump(std::vector<Rosbag2QoS>) as written by rosbag2 (qos.cpp, version 9)
    inf = '    sec: 9223372036\n    nsec: 854775807\n'
    expected = (
        '- history: unknown\n  depth: 0\n  reliability: reliable\n'
        '  durability: transient_local\n'
        '  deadline:\n' + inf + '  lifespan:\n' + inf + '  liveliness: automatic\n'
        '  liveliness_lease_duration:\n' + inf + '  avoid_ros_namespace_conventions: false\n'
        '- history: keep_last\n  depth: 10\n  reliability: best_effort\n'
        '  durability: volatile\n'
        '  deadline:\n    sec: 1\n    nsec: 500000000\n  lifespan:\n' + inf
        + '  liveliness: automatic\n  liveliness_lease_duration:\n' + inf
        + '  avoid_ros_namespace_conventions: false')
    assert bag_format.serialize_qos_profiles(profiles) == expected
    assert bag_format.serialize_qos_profiles([]) == '[]'
    assert bag_format.parse_qos_profiles(expected) == profiles


def test_yaml_scalars_are_quoted_when_needed():
    doc = {'a': '', 'b': 'true', 'c': '12', 'd': '{"x": 1}', 'e': 'plain/text_1', 'f': None,
           'g': [], 'h': {}}
    text = bag_format.dump_yaml(doc)
    assert yaml.safe_load(text) == {**doc, 'f': None}
    assert 'e: plain/text_1' in text and 'a: ""' in text and 'f: ~' in text


def _write_bag(path, n=200, compression='none', chunk_size=4096):
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64MultiArray

    w = BagWriter(path, compression=compression, chunk_size=chunk_size,
                  custom_data={'scenario': 'unit'})
    w.add_topic('/odometry', 'nav_msgs/msg/Odometry',
                [bag_format.qos_dict(history='unknown', depth=0)], 'RIHS01_' + '0' * 64)
    w.add_topic('/cmd', 'std_msgs/msg/Float64MultiArray',
                [bag_format.qos_dict(durability='transient_local')])
    for i in range(n):
        m = Odometry()
        m.pose.pose.position.x = float(i)
        w.write('/odometry', serialize_message(m), 1_000_000 + i * 1000, 999_000 + i * 1000)
        w.write('/cmd', serialize_message(Float64MultiArray(data=[i, 2.0 * i])),
                1_000_500 + i * 1000)
    return w.close()


@pytest.mark.parametrize('compression', ['none', 'zstd', 'lz4'])
def test_written_bag_layout(tmp_path, compression):
    bag = tmp_path / 'run_a'
    stats = _write_bag(str(bag), compression=compression)
    assert sorted(os.listdir(bag)) == ['metadata.yaml', 'recording_stats.json', 'run_a_0.mcap']
    assert stats['written_total'] == 400 and stats['lost_total'] == 0

    from mcap.reader import make_reader

    with open(bag / 'run_a_0.mcap', 'rb') as f:
        reader = make_reader(f)
        header = reader.get_header()
        summary = reader.get_summary()
        metas = list(reader.iter_metadata())
    assert header.profile == 'ros2' and header.library.startswith('birotor_tools')
    assert {s.name: s.encoding for s in summary.schemas.values()} == {
        'nav_msgs/msg/Odometry': 'ros2msg', 'std_msgs/msg/Float64MultiArray': 'ros2msg'}
    chans = {c.topic: c for c in summary.channels.values()}
    assert set(chans) == {'/odometry', '/cmd'}
    assert all(c.message_encoding == 'cdr' for c in chans.values())
    assert chans['/odometry'].metadata['topic_type_hash'] == 'RIHS01_' + '0' * 64
    qos = bag_format.parse_qos_profiles(chans['/cmd'].metadata['offered_qos_profiles'])
    assert qos[0]['durability'] == 'transient_local'
    assert summary.statistics.message_count == 400
    assert summary.statistics.chunk_count > 1
    if compression != 'none':
        assert {ci.compression for ci in summary.chunk_indexes} == {compression}
    # the rosbag2 metadata record: written at open and at close, the last one is complete
    assert [m.name for m in metas] == ['rosbag2', 'rosbag2']
    final = yaml.safe_load(metas[-1].metadata['serialized_metadata'])
    assert final['message_count'] == 400 and final['version'] == 9
    assert final['ros_distro'] == os.environ.get('ROS_DISTRO', 'jazzy')

    meta = bag_format.read_metadata_yaml(str(bag / 'metadata.yaml'))
    assert meta == final
    assert list(meta) == ['version', 'storage_identifier', 'duration', 'starting_time',
                          'message_count', 'topics_with_message_count', 'compression_format',
                          'compression_mode', 'relative_file_paths', 'files', 'custom_data',
                          'ros_distro']
    assert meta['storage_identifier'] == 'mcap'
    assert meta['relative_file_paths'] == ['run_a_0.mcap']
    assert meta['starting_time']['nanoseconds_since_epoch'] == 1_000_000
    assert meta['duration']['nanoseconds'] == 199_500
    assert meta['custom_data'] == {'scenario': 'unit'}
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in meta['topics_with_message_count']}
    assert counts == {'/odometry': 200, '/cmd': 200}
    odom = meta['topics_with_message_count'][0]['topic_metadata']
    assert isinstance(odom['offered_qos_profiles'], list)  # a YAML list in version 9
    assert odom['type_description_hash'] == 'RIHS01_' + '0' * 64


def test_independent_reader_accepts_the_bag(tmp_path):
    """rosbags' rosbag2 reader (metadata.yaml v9 + MCAP storage) reads the bag."""
    Reader = pytest.importorskip('rosbags.rosbag2').Reader

    bag = tmp_path / 'run_b'
    _write_bag(str(bag), compression='zstd')
    with Reader(bag) as r:
        assert r.message_count == 400 and r.ros_distro
        conns = {c.topic: c for c in r.connections}
        assert conns['/odometry'].msgtype == 'nav_msgs/msg/Odometry'
        assert conns['/odometry'].msgcount == 200
        assert conns['/cmd'].ext.offered_qos_profiles[0].durability.name == 'TRANSIENT_LOCAL'
        assert sum(1 for _ in r.messages()) == 400


def test_reader_decodes_and_filters(tmp_path):
    bag = tmp_path / 'run_c'
    _write_bag(str(bag))
    reader = BagReader(str(bag))
    topics = reader.topics()
    assert {k: v.message_count for k, v in topics.items()} == {'/odometry': 200, '/cmd': 200}
    xs = [m.pose.pose.position.x for _t, _ty, _lt, m in reader.iter_messages(['odometry'])]
    assert xs == [float(i) for i in range(200)]
    raw = list(reader.iter_raw(['/cmd']))
    assert len(raw) == 200 and raw[0].log_time == 1_000_500 and raw[0].sequence == 1
    assert BagReader(str(bag / 'run_c_0.mcap')).topics().keys() == topics.keys()
    assert not reader.truncated


def test_truncated_file_is_read_up_to_the_last_complete_chunk(tmp_path):
    bag = tmp_path / 'run_d'
    _write_bag(str(bag), n=400, chunk_size=8192)
    data = (bag / 'run_d_0.mcap').read_bytes()
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(data[:len(data) // 2])
    reader = BagReader(str(cut))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        n = sum(1 for _ in reader.iter_messages())
    assert reader.truncated
    assert any(issubclass(w.category, TruncatedBagWarning) and str(cut) in str(w.message)
               for w in caught)
    assert 100 < n < 800


@pytest.mark.parametrize('damage', ['missing', 'empty', 'garbage', 'bad_magic', 'header_only',
                                    'flipped_chunk', 'dir_without_mcap'])
def test_unreadable_bags_raise_bag_error(tmp_path, damage):
    bag = tmp_path / 'run_e'
    _write_bag(str(bag))
    mcap = bag / 'run_e_0.mcap'
    target = str(mcap)
    data = mcap.read_bytes()
    if damage == 'missing':
        target = str(tmp_path / 'nothing_here')
    elif damage == 'empty':
        mcap.write_bytes(b'')
    elif damage == 'garbage':
        mcap.write_bytes(b'\x00' * 5000)
    elif damage == 'bad_magic':
        mcap.write_bytes(b'NOTMCAP!' + data[8:])
    elif damage == 'header_only':
        mcap.write_bytes(data[:40])
    elif damage == 'flipped_chunk':
        mid = len(data) // 3
        mcap.write_bytes(data[:mid] + bytes(b ^ 0xFF for b in data[mid:mid + 64])
                         + data[mid + 64:])
    elif damage == 'dir_without_mcap':
        shutil.rmtree(bag)
        os.makedirs(bag)
        target = str(bag)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        with pytest.raises(BagError) as info:
            list(BagReader(target).iter_messages())
    assert info.value.path == target or info.value.path.startswith(target)
    assert target in str(info.value)


def test_output_folder_must_not_exist(tmp_path):
    bag = tmp_path / 'run_f'
    _write_bag(str(bag), n=1)
    with pytest.raises(BagError, match='already exists'):
        BagWriter(str(bag))


def test_foxglove_layout_is_well_formed():
    import json

    path = os.path.join(PKG_DIR, '..', '..', 'foxglove', 'birotor_layout.json')
    with open(path) as f:
        doc = json.load(f)
    assert set(doc) >= {'configById', 'layout', 'globalVariables', 'userNodes',
                        'playbackConfig'}

    def leaves(node):
        if isinstance(node, str):
            return [node]
        assert node['direction'] in ('row', 'column') and 0 < node['splitPercentage'] < 100
        return leaves(node['first']) + leaves(node['second'])

    ids = leaves(doc['layout'])
    assert sorted(ids) == sorted(doc['configById'])  # every panel placed once, none missing
    for panel in doc['configById'].values():  # Foxglove's and Lichtblick's title keys
        assert panel['foxglovePanelTitle'] and \
            panel['lichtblickPanelTitle'] == panel['foxglovePanelTitle']
    three_d = doc['configById']['3D!birotor']
    # close behind the vehicle, its position followed (not its spin)
    assert (three_d['followTf'], three_d['followMode']) == ('base_link', 'follow-position')
    assert 1.0 <= three_d['cameraState']['distance'] <= 5.0
    assert three_d['layers']['grid']['frameId'] == 'odom'
    assert {'/vehicle/transform', '/vehicle/markers', '/vehicle/trail',
            '/trajectory/path'} <= set(three_d['topics'])
    assert all(t['visible'] for t in three_d['topics'].values())
    plotted = {p['value'] for k, c in doc['configById'].items() if k.startswith('Plot!')
               for p in c['paths']}
    assert plotted == {'/controller/state.' + f for f in (
        'position_error_norm', 'angle_error', 'yaw_rate', 'roll', 'rotor_speed_command[0]',
        'rotor_speed_command[1]', 'rotor_speed_command[2]', 'rotor_speed_command[3]')}
    states = doc['configById']['StateTransitions!flight_mode']['paths']
    # the one-period FAILURE_DETECTED segment is filtered out: its label would cover the others
    assert [p['value'] for p in states] == ['/flight_mode{mode!=1}.mode',
                                            '/flight_mode.failed_motor', '/flight_mode.reason']


def test_the_core_needs_no_rclpy():
    import subprocess

    code = ('import sys\n'
            'import birotor_tools.bag_format, birotor_tools.bag_reader\n'
            'import birotor_tools.bag_writer, birotor_tools.metrics, birotor_tools.report\n'
            'import birotor_tools.record_node, birotor_tools.play_node\n'
            'import birotor_tools.foxglove_bridge\n'
            "assert 'rclpy' not in sys.modules, 'rclpy imported'\n")
    env = dict(os.environ, PYTHONPATH=PKG_DIR + os.pathsep + os.environ.get('PYTHONPATH', ''))
    proc = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
