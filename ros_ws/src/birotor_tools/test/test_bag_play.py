"""The player over DDS: timing, /clock, recorded QoS, errors (loopback only)."""

import os
import subprocess
import sys
import time

import numpy as np
import pytest

from birotor_tools.bag_format import qos_dict
from birotor_tools.bag_writer import BagWriter

PKG_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'

BAG_T0 = 50_000_000_000  # log time of the first message: 50 s (a sim-time bag)
N_ODOM = 60
PERIOD_NS = 20_000_000   # 20 ms between odometry messages
MODE_AT = (0, 30)        # flight_mode messages at these odometry indexes


def _env():
    env = dict(os.environ)
    env['PYTHONPATH'] = PKG_DIR + os.pathsep + env.get('PYTHONPATH', '')
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    return env


def wait_for(condition, timeout, what, spin=None):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return
        if spin is not None:
            spin()
        else:
            time.sleep(0.01)
    raise AssertionError(f'timed out after {timeout} s waiting for {what}')


@pytest.fixture(scope='module')
def play_bag(tmp_path_factory):
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock

    from birotor_msgs.msg import FlightMode

    bag = str(tmp_path_factory.mktemp('play') / 'replay_me')
    w = BagWriter(bag, chunk_size=4096)
    w.add_topic('/odometry', 'nav_msgs/msg/Odometry', [qos_dict(history='unknown', depth=0)])
    w.add_topic('/flight_mode', 'birotor_msgs/msg/FlightMode',
                [qos_dict(history='unknown', depth=0, durability='transient_local')])
    w.add_topic('/clock', 'rosgraph_msgs/msg/Clock', [qos_dict(reliability='best_effort')])
    for i in range(N_ODOM):
        t = BAG_T0 + i * PERIOD_NS
        c = Clock()
        c.clock.sec, c.clock.nanosec = t // 1_000_000_000, t % 1_000_000_000
        w.write('/clock', serialize_message(c), t)
        if i in MODE_AT:
            w.write('/flight_mode', serialize_message(FlightMode(mode=2, detail=f'i={i}')), t)
        m = Odometry()
        m.pose.pose.position.x = float(i)
        w.write('/odometry', serialize_message(m), t)
    w.close()
    return bag


@pytest.fixture
def ros():
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('play_test_listener', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    yield node, executor
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown(context=context)


def _start_player(bag, *params):
    cmd = [sys.executable, '-m', 'birotor_tools.play_node', bag, '--ros-args']
    for p in params:
        cmd += ['-p', p]
    return subprocess.Popen(cmd, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


@pytest.mark.parametrize('rate', [1.0, 2.0])
def test_replay_timing_clock_and_qos(play_bag, ros, rate):
    from nav_msgs.msg import Odometry
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    from birotor_msgs.msg import FlightMode

    node, executor = ros
    odom, modes, clocks = [], [], []
    # a controller's subscriptions: reliable odometry, latched flight mode, /clock
    # the publication time of each message is its DDS source timestamp (player's clock)
    node.create_subscription(
        Odometry, 'odometry',
        lambda m, info: odom.append((info['source_timestamp'] / 1e9, m.pose.pose.position.x)),
        QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    node.create_subscription(
        FlightMode, 'flight_mode', lambda m: modes.append(m.detail),
        QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.TRANSIENT_LOCAL))
    node.create_subscription(
        Clock, '/clock', lambda m: clocks.append(m.clock.sec * 1_000_000_000 + m.clock.nanosec),
        QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT))
    proc = _start_player(play_bag, f'rate:={rate}', 'publish_clock:=true',
                         "wait_for_subscribers:=['/odometry', '/flight_mode', '/clock']")
    try:
        def spin():
            executor.spin_once(timeout_sec=0.01)

        wait_for(lambda: all(node.get_publishers_info_by_topic(t)
                             for t in ('/flight_mode', '/odometry', '/clock')), 20,
                 'the player', spin)
        info = node.get_publishers_info_by_topic('/flight_mode')[0].qos_profile
        assert info.durability == DurabilityPolicy.TRANSIENT_LOCAL
        assert info.reliability == ReliabilityPolicy.RELIABLE
        oinfo = node.get_publishers_info_by_topic('/odometry')[0].qos_profile
        assert oinfo.durability == DurabilityPolicy.VOLATILE
        wait_for(lambda: len(odom) == N_ODOM or proc.poll() is not None, 30,
                 'the replayed odometry', spin)
        out, err = proc.communicate(timeout=20)
        last = BAG_T0 + (N_ODOM - 1) * PERIOD_NS
        wait_for(lambda: clocks and clocks[-1] == last, 5, 'the last /clock tick', spin)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err
    assert f'published {N_ODOM + len(MODE_AT)} messages' in out  # not the bag's /clock
    assert [x for _t, x in odom] == [float(i) for i in range(N_ODOM)]
    assert modes == [f'i={i}' for i in MODE_AT]
    # timing: publication offsets follow the log-time offsets scaled by the rate (a 2-core
    # machine running the suite may delay a single message; the bulk must be on time)
    t0 = odom[0][0]
    errors = np.array([abs((t - t0) - i * PERIOD_NS / 1e9 / rate)
                       for i, (t, _x) in enumerate(odom)])
    assert np.median(errors) < 0.003, errors
    assert np.percentile(errors, 90) < 0.010, errors
    assert errors.max() < 0.100, errors
    span = odom[-1][0] - t0
    assert span == pytest.approx((N_ODOM - 1) * PERIOD_NS / 1e9 / rate, rel=0.03, abs=0.01)
    # /clock from the player (the bag's own /clock is not replayed on top): the log times
    assert clocks and clocks == sorted(clocks)
    assert clocks[0] >= BAG_T0 and clocks[-1] == last
    # one tick at each message's log time, ticks in between while waiting (best effort: a
    # lost tick is tolerated)
    ticks = set(range(BAG_T0, BAG_T0 + N_ODOM * PERIOD_NS, PERIOD_NS))
    assert len(ticks & set(clocks)) >= N_ODOM - 3


def test_replay_selected_topics_without_clock(play_bag, ros):
    from nav_msgs.msg import Odometry
    from rclpy.qos import QoSProfile

    node, executor = ros
    got = []
    node.create_subscription(Odometry, 'odometry', lambda m: got.append(m), QoSProfile(depth=100))
    proc = _start_player(play_bag, 'rate:=10.0', "topics:=['/odometry']",
                         "wait_for_subscribers:=['/odometry']")
    try:
        wait_for(lambda: len(got) == N_ODOM or proc.poll() is not None, 30, 'the replay',
                 lambda: executor.spin_once(timeout_sec=0.01))
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err
    assert f'published {N_ODOM} messages' in out
    assert len(got) == N_ODOM
    assert not node.get_publishers_info_by_topic('/flight_mode')


@pytest.mark.parametrize('kind', ['garbage', 'truncated', 'missing'])
def test_player_unreadable_bag_is_a_clear_error(tmp_path, play_bag, kind):
    bad = tmp_path / 'broken.mcap'
    if kind == 'garbage':
        bad.write_bytes(b'\x89MCAP0\r\n' + os.urandom(3000))
    elif kind == 'truncated':
        with open(os.path.join(play_bag, 'replay_me_0.mcap'), 'rb') as f:
            bad.write_bytes(f.read(300))
    proc = _start_player(str(bad))
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 1, (out, err)
    assert 'play: error:' in err and str(bad) in err
    assert 'Traceback' not in err
