"""The recorder against real publishers over DDS (loopback only; ROS_DOMAIN_ID of the run).

Each test has its own rclpy Context; waits poll a condition with a timeout; the recorder runs
as a subprocess (``python -m birotor_tools.record_node``) and is stopped with SIGINT.
"""

from __future__ import annotations

import math
import os
import signal
import time
import warnings

import pytest
import yaml

from birotor_testing import RecorderProcess, child_environment
from birotor_tools import bag_format
from birotor_tools.bag_reader import BagReader
from birotor_tools.record_node import ReceiptClock

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'


def wait_for(condition, timeout, what):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return
        time.sleep(0.01)
    raise AssertionError(f'timed out after {timeout} s waiting for {what}')



@pytest.fixture
def ros():
    """(context, node) of this test; torn down in reverse order."""
    import rclpy

    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('bag_test_publisher', context=context)
    yield context, node
    node.destroy_node()
    rclpy.shutdown(context=context)


def _qos(depth=100, latched=False):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                                  else DurabilityPolicy.VOLATILE))


def _odometry(i):
    from nav_msgs.msg import Odometry

    m = Odometry()
    m.header.frame_id = 'odom'
    m.header.stamp.sec, m.header.stamp.nanosec = 100 + i // 1000, (i % 1000) * 1_000_000
    m.child_frame_id = 'base_link'
    m.pose.pose.position.x = 0.001 * i
    m.pose.pose.position.z = 3.0 - 0.0001 * i
    m.pose.pose.orientation.w = math.cos(0.001 * i)
    m.pose.pose.orientation.z = math.sin(0.001 * i)
    m.pose.covariance[0] = 0.01
    m.twist.twist.angular.z = -0.02 * i
    return m


def _array(i):
    from std_msgs.msg import Float64MultiArray

    return Float64MultiArray(data=[float(i) + k / 13 for k in range(13)])


def _state(i):
    from birotor_msgs.msg import ControllerState

    m = ControllerState(law=2, controlled_axis=1, position_error_norm=0.01 * i,
                        yaw_rate=-0.1 * i, any_saturated=bool(i % 2))
    m.rotor_speed_command = [700.0 + i, 0.0, 710.0 + i, 0.0]
    m.saturated = [bool(i % 2), False, False, False]
    return m


def _decode_checks(bag_dir, sent):
    """Every message decodes against the bag's own schema with two independent decoders
    (mcap_ros2 and rosbags) and re-encodes to the recorded bytes; it equals what was sent."""
    from mcap_ros2._dynamic import serialize_dynamic
    from rclpy.serialization import deserialize_message

    from birotor_tools.record_node import import_message_class

    try:  # the second independent decoder (requirements-py.txt: rosbags)
        import rosbags.typesys as rosbags_typesys
    except ImportError:  # pragma: no cover
        rosbags_typesys = None
        warnings.warn('rosbags is not installed: only mcap_ros2 decodes the bag', stacklevel=1)

    reader = BagReader(bag_dir)
    topics = reader.topics()
    schemas = {}
    for mf in reader._mcaps:
        for s in mf.schemas.values():
            schemas[s.name] = s.data.decode()
    store = None
    if rosbags_typesys is not None:
        store = rosbags_typesys.get_typestore(rosbags_typesys.Stores.EMPTY)
        for name, text in schemas.items():
            store.register(rosbags_typesys.get_types_from_msg(text, name))
    encoders = {name: serialize_dynamic(name, text)[name] for name, text in schemas.items()}

    got = {t: [] for t in topics}
    decoded = dict.fromkeys(topics, 0)
    pairs = zip(reader.iter_messages(), reader.iter_raw(), strict=True)
    for (topic, typ, _log, msg), raw in pairs:
        assert raw.topic == topic
        data = raw.data
        # 1) mcap_ros2: decode, re-encode; the bytes are the recorded ones except CDR
        #    alignment padding (Fast CDR leaves padding bytes unset, also after an empty
        #    sequence), i.e. every differing byte is one the decoder never reads
        again = encoders[typ](msg)
        assert len(data) - 8 < len(again) <= len(data)
        assert all(a == b or b == 0 for a, b in zip(data, again, strict=False)), topic
        assert data[:4] == again[:4]
        # 2) rosbags: decode against the same schema text, re-encode to the same bytes
        if store is not None:
            msg2 = store.deserialize_cdr(data, typ)
            again2 = store.serialize_cdr(msg2, typ)
            assert again2 == again
        # 3) what the publisher sent
        got[topic].append(deserialize_message(data, import_message_class(typ)))
        decoded[topic] += 1
    for topic, msgs in sent.items():
        assert got[topic] == msgs, topic
    return topics, decoded


@pytest.mark.parametrize('batch_period', [0.0, 0.005], ids=['each-message', 'batched'])
def test_record_real_publishers_at_1khz(ros, tmp_path, batch_period):
    from nav_msgs.msg import Odometry
    from rclpy.duration import Duration
    from std_msgs.msg import Float64MultiArray

    from birotor_msgs.msg import ControllerState, FlightMode, Touchdown

    _context, node = ros
    pubs = {
        '/odometry': node.create_publisher(Odometry, 'odometry', _qos()),
        '/rotor_speeds/command': node.create_publisher(Float64MultiArray,
                                                       'rotor_speeds/command', _qos()),
        '/controller/state': node.create_publisher(ControllerState, 'controller/state',
                                                   _qos()),
        '/flight_mode': node.create_publisher(FlightMode, 'flight_mode',
                                              _qos(depth=1, latched=True)),
        '/touchdown': node.create_publisher(Touchdown, 'touchdown',
                                            _qos(depth=1, latched=True)),
    }
    sent = {t: [] for t in pubs}
    # latched, published before the recorder exists: it must still be recorded
    mode = FlightMode(mode=2, failed_motor=2, reason=2, detail='before the recorder')
    mode.motors_off = [False, True, False, True]
    pubs['/flight_mode'].publish(mode)
    sent['/flight_mode'].append(mode)
    td = Touchdown(vertical_speed=0.4, horizontal_speed=0.1, tilt=0.05)
    td.position.x = 2.0
    pubs['/touchdown'].publish(td)
    sent['/touchdown'].append(td)

    bag = str(tmp_path / 'rec_run')
    rec = RecorderProcess(bag, list(pubs) + ['/not_published'], compression='zstd',
                          extra_params={'custom_data': ['scenario=unit test', 'seed=7'],
                                        'batch_period': batch_period},
                          env=child_environment())
    with rec:
        assert rec.wait_started(20), rec.stop().stderr
        wait_for(lambda: all(p.get_subscription_count() > 0 for p in pubs.values()), 20,
                 'the recorder to subscribe to every topic')
        # ~1000 msg/s in total for 3 s: odometry 500 Hz, array 400 Hz, state 100 Hz
        rate_plan = [('/odometry', _odometry, 5), ('/rotor_speeds/command', _array, 4),
                     ('/controller/state', _state, 1)]
        t0 = time.monotonic()
        tick = 0
        while tick < 300:  # 300 ticks of 10 ms
            target = t0 + tick * 0.01
            now = time.monotonic()
            if now < target:
                time.sleep(target - now)
            for topic, make, per_tick in rate_plan:
                for k in range(per_tick):
                    m = make(tick * per_tick + k)
                    pubs[topic].publish(m)
                    sent[topic].append(m)
            if tick % 100 == 50:
                mode = FlightMode(mode=3, reason=3, detail=f'tick {tick}')
                pubs['/flight_mode'].publish(mode)
                sent['/flight_mode'].append(mode)
            tick += 1
        elapsed = time.monotonic() - t0
        for p in pubs.values():
            assert p.wait_for_all_acked(Duration(seconds=10))
        result = rec.stop()
    total_sent = sum(len(v) for v in sent.values())
    assert elapsed < 4.5 and total_sent / elapsed > 800
    assert result.returncode == 0, result.stderr
    assert 'Traceback' not in result.stderr
    stats = result.stats
    assert stats['closed_cleanly'] and stats['lost_total'] == 0
    assert stats['sequence_gaps_total'] == 0  # one publisher per topic: no loss in transport
    for topic, msgs in sent.items():
        assert stats['topics'][topic]['received'] == len(msgs), topic
        assert stats['topics'][topic]['written'] == len(msgs), topic
    assert '/not_published' not in stats['topics']
    assert 'total' in result.stdout and str(stats['written_total']) in result.stdout

    topics, decoded = _decode_checks(bag, sent)
    assert decoded == {t: len(m) for t, m in sent.items()}

    # recorded QoS, type hash and metadata.yaml against the MCAP's own summary
    endpoint = {t: node.get_publishers_info_by_topic(t)[0] for t in pubs}
    for t, info in topics.items():
        assert info.type_description_hash == str(endpoint[t].topic_type_hash)
        assert info.type_description_hash.startswith('RIHS01_')
        q = info.offered_qos_profiles[0]
        assert q['reliability'] == 'reliable'
        want = 'transient_local' if t in ('/flight_mode', '/touchdown') else 'volatile'
        assert q['durability'] == want
    meta = bag_format.read_metadata_yaml(os.path.join(bag, 'metadata.yaml'))
    from mcap.reader import make_reader

    with open(os.path.join(bag, 'rec_run_0.mcap'), 'rb') as f:
        summary = make_reader(f).get_summary()
    st = summary.statistics
    assert meta['message_count'] == st.message_count == total_sent
    assert meta['starting_time']['nanoseconds_since_epoch'] == st.message_start_time
    assert meta['duration']['nanoseconds'] == st.message_end_time - st.message_start_time
    by_channel = {summary.channels[c].topic: n for c, n in st.channel_message_counts.items()}
    for entry in meta['topics_with_message_count']:
        name = entry['topic_metadata']['name']
        assert entry['message_count'] == by_channel[name] == len(sent[name])
        assert entry['topic_metadata']['type'] == topics[name].type
    assert meta['files'][0]['path'] == meta['relative_file_paths'][0] == 'rec_run_0.mcap'
    assert meta['custom_data'] == {'scenario': 'unit test', 'seed': '7'}
    assert {ci.compression for ci in summary.chunk_indexes} == {'zstd'}


def test_sigkilled_recording_is_readable(ros, tmp_path):
    from rclpy.duration import Duration
    from std_msgs.msg import Float64MultiArray

    _context, node = ros
    pub = node.create_publisher(Float64MultiArray, 'killed/array', _qos())
    bag = str(tmp_path / 'killed_run')
    rec = RecorderProcess(bag, ['/killed/array'], extra_params={'flush_interval': 0.2},
                          env=child_environment())
    with rec:
        assert rec.wait_started(20)
        wait_for(lambda: pub.get_subscription_count() > 0, 20, 'the recorder to subscribe')
        meta_path = os.path.join(bag, 'metadata.yaml')

        def flushed():
            try:
                with open(meta_path) as f:
                    return yaml.safe_load(f)['rosbag2_bagfile_information']['message_count']
            except (OSError, KeyError, TypeError):
                return 0

        i = 0
        deadline = time.monotonic() + 20
        while flushed() < 200 and time.monotonic() < deadline:  # until chunks are on disk
            pub.publish(_array(i))
            i += 1
            time.sleep(0.002)
        assert pub.wait_for_all_acked(Duration(seconds=5))
        on_disk = flushed()
        assert on_disk >= 200
        result = rec.kill()
    assert result.returncode == -signal.SIGKILL and result.stats is None
    reader = BagReader(bag)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        values = [m.data[0] for _t, _ty, _lt, m in reader.iter_messages()]
    assert reader.truncated and any('truncated' in str(w.message) for w in caught)
    assert len(values) >= on_disk
    assert values == [float(k) for k in range(len(values))]  # a gap-free prefix


def test_use_sim_time_log_times_are_sim_time(ros, tmp_path):
    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64MultiArray

    _context, node = ros
    clock = node.create_publisher(Clock, '/clock',
                                  QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    pub = node.create_publisher(Float64MultiArray, 'sim/array', _qos())
    bag = str(tmp_path / 'sim_run')
    rec = RecorderProcess(bag, ['/sim/array'], use_sim_time=True, env=child_environment())
    with rec:
        assert rec.wait_subscribed(['/sim/array'], 20), rec.stop().stderr
        wait_for(lambda: pub.get_subscription_count() > 0 and clock.get_subscription_count()
                 > 0, 20, 'the recorder to subscribe to /clock and the topic')
        stamps = []
        for k in range(20):
            c = Clock()
            c.clock.sec, c.clock.nanosec = 5000 + k, 0
            clock.publish(c)
            assert clock.wait_for_all_acked(Duration(seconds=5))
            pub.publish(_array(k))
            stamps.append((5000 + k) * 1_000_000_000)
        assert pub.wait_for_all_acked(Duration(seconds=5))
        result = rec.stop(sig=signal.SIGTERM)  # SIGTERM closes the bag as SIGINT does
    assert result.returncode == 0, result.stderr
    assert result.stats['closed_cleanly'] and 'Traceback' not in result.stderr
    logs = [m.log_time for m in BagReader(bag).iter_raw()]
    assert len(logs) == 20
    # each message is stamped with the sim time of its receipt (the recorder's ROS clock
    # when its callback runs): not before the tick that preceded its publication, not after
    # the last tick, in order; and not wall time
    pairs = list(zip(stamps, logs, strict=True))
    assert all(s <= t <= stamps[-1] for s, t in pairs), pairs
    assert logs == sorted(logs)


def test_receipt_clock_gives_the_tick_received_last_before():
    clock = ReceiptClock(keep=3)
    assert clock.sim_time_at(100) is None and clock.last_received_ns is None
    clock.add(100, 5_000)
    clock.add(200, 5_010)
    clock.add(150, 5_005)  # out of order: kept in reception order
    assert [clock.sim_time_at(t) for t in (99, 100, 149, 150, 199, 200, 10**9)] == [
        None, 5_000, 5_000, 5_005, 5_005, 5_010, 5_010]
    assert clock.last_received_ns == 200
    for k in range(3, 10):  # beyond 2 * keep the oldest go, the newest `keep` stay
        clock.add(100 * k, 5_000 + 10 * k)
    assert clock.sim_time_at(900) == 5_090 and clock.sim_time_at(700) == 5_070
    assert clock.sim_time_at(150) is None
    with pytest.raises(ValueError):
        ReceiptClock(keep=0)


@pytest.mark.parametrize('batch_period', [0.0, 0.05], ids=['each-message', 'batched'])
def test_log_times_are_the_tick_before_each_message(ros, tmp_path, batch_period):
    """Lock-step bursts (tick k, then message k): each message is logged at tick k exactly
    (ReceiptClock), whenever the recorder takes it: in 50 ms batches that hold dozens of
    steps, or one by one while ticks keep coming."""
    from rclpy.duration import Duration
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64MultiArray

    _context, node = ros
    clock = node.create_publisher(Clock, '/clock', _qos(depth=1000))
    pub = node.create_publisher(Float64MultiArray, 'sim/burst', _qos(depth=1000))
    bag = str(tmp_path / 'burst_run')
    rec = RecorderProcess(bag, ['/sim/burst'], use_sim_time=True, env=child_environment(),
                          extra_params={'batch_period': batch_period})
    steps = 300
    with rec:
        assert rec.wait_subscribed(['/sim/burst'], 20), rec.stop().stderr
        wait_for(lambda: pub.get_subscription_count() > 0
                 and clock.get_subscription_count() >= 2, 20,
                 "the recorder's time source and receipt clock to subscribe to /clock")
        time.sleep(0.3)  # its receipt clock's subscription matches the publisher
        for k in range(steps):
            c = Clock()
            c.clock.sec, c.clock.nanosec = 7000 + k // 100, (k % 100) * 10_000_000
            clock.publish(c)
            pub.publish(_array(k))
            if k % 20 == 19:
                time.sleep(0.002)  # about 2 ms per 20 steps: a batch holds dozens of them
        assert pub.wait_for_all_acked(Duration(seconds=5))
        assert clock.wait_for_all_acked(Duration(seconds=5))
        result = rec.stop(sig=signal.SIGINT)
    assert result.returncode == 0, result.stderr
    logs = [m.log_time for m in BagReader(bag).iter_raw()]
    ticks = [7000 * 10**9 + k * 10_000_000 for k in range(steps)]
    assert logs == ticks, [(k, t, lt) for k, (t, lt) in enumerate(zip(ticks, logs, strict=False))
                           if t != lt][:10]


def test_recorder_refuses_an_existing_output(tmp_path):
    out = tmp_path / 'taken'
    out.mkdir()
    (out / 'something').write_text('x')
    rec = RecorderProcess(str(out), ['/x'], env=child_environment())
    rec.wait(30)  # it exits by itself
    result = rec.stop()
    assert result.returncode == 1
    assert 'record: error:' in result.stderr and str(out) in result.stderr
    assert 'Traceback' not in result.stderr


def test_recorder_refuses_a_bad_batch_period(tmp_path):
    rec = RecorderProcess(str(tmp_path / 'bag'), ['/x'], env=child_environment(),
                          extra_params={'batch_period': 5.0})
    rec.wait(30)  # it exits by itself
    result = rec.stop()
    assert result.returncode == 2
    assert 'batch_period must be in [0, 1] s' in result.stderr
    assert 'Traceback' not in result.stderr


def test_sequence_gaps_are_not_invented_by_a_second_publisher(ros, tmp_path):
    from rclpy.duration import Duration
    from std_msgs.msg import Float64MultiArray

    _context, node = ros
    first = node.create_publisher(Float64MultiArray, 'two/pubs', _qos())
    bag = str(tmp_path / 'two_pubs')
    rec = RecorderProcess(bag, ['/two/pubs'], env=child_environment())
    with rec:
        assert rec.wait_subscribed(['/two/pubs'], 20), rec.stop().stderr
        wait_for(lambda: first.get_subscription_count() > 0, 20, 'the recorder to match')
        for i in range(20):
            first.publish(_array(i))
        second = node.create_publisher(Float64MultiArray, 'two/pubs', _qos())
        wait_for(lambda: second.get_subscription_count() > 0, 20, 'the second publisher')
        for i in range(20, 60):  # interleaved: sequences 21.. of one and 1.. of the other
            (first if i % 2 else second).publish(_array(i))
        for pub in (first, second):
            assert pub.wait_for_all_acked(Duration(seconds=5))
        result = rec.stop()
    assert result.returncode == 0, result.stderr
    topic = result.stats['topics']['/two/pubs']
    assert topic['written'] == 60
    assert topic['sequence_gaps'] == 0 and result.stats['sequence_gaps_total'] == 0
    assert topic['sequence_tracked'] is False


@pytest.mark.parametrize('count', [20, 150])
def test_many_messages_before_any_clock_are_warned_about(ros, tmp_path, count):
    """use_sim_time and no /clock: a simulation's start-up (a few messages at time 0) is
    expected; many messages at time 0 mean nothing publishes /clock, and that is said."""
    from rclpy.duration import Duration
    from std_msgs.msg import Float64MultiArray

    from birotor_tools.record_node import EARLY_MESSAGES_WARNING

    _context, node = ros
    publisher = node.create_publisher(Float64MultiArray, 'no/clock', _qos())
    rec = RecorderProcess(str(tmp_path / 'no_clock'), ['/no/clock'], use_sim_time=True,
                          env=child_environment())
    with rec:
        assert rec.wait_subscribed(['/no/clock'], 20), rec.stop().stderr
        wait_for(lambda: publisher.get_subscription_count() > 0, 20, 'the recorder to match')
        for i in range(count):
            publisher.publish(_array(i))
        assert publisher.wait_for_all_acked(Duration(seconds=5))
        result = rec.stop()
    assert result.returncode == 0, result.stderr
    assert result.stats['topics']['/no/clock']['written'] == count
    warned = 'messages received before the first /clock' in result.stderr
    assert warned == (count >= EARLY_MESSAGES_WARNING), result.stderr
