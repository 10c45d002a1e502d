"""The Foxglove bridge: its ROS-free core, then the live graph through a real WebSocket client.

The client is the `websockets` package speaking the Foxglove WebSocket protocol (subprotocol
``foxglove.sdk.v1``, what the SDK's server serves and Foxglove opens): JSON ops for server
info, channels and services, binary frames for messages, time and service responses.
Every server is started with port 0 and its own Context, and always stopped.
"""

from __future__ import annotations

import contextlib
import json
from pathlib import Path
import re
import signal
import subprocess
import sys
import time

import foxglove
from mcap.reader import make_reader
from mcap_ros2._dynamic import generate_dynamic
import pytest
from test_scenarios_e2e import NON_DETERMINISTIC, _env, _summary

from birotor_node_kit.processes import reset_signals_in_child
from birotor_tools import bag_format
from birotor_tools.foxglove_bridge import (
    BridgeConfig,
    BridgeListener,
    ChannelTable,
    ClientPublishing,
    SubscriptionCounts,
    allowed,
    service_schema,
)
from birotor_tools.foxglove_client import FoxgloveClient, decoder, encoder

ROOT = Path(__file__).resolve().parents[4]


# ---- the ROS-free core ----------------------------------------------------------------------
def _definitions(tmp_path: Path) -> bag_format.MessageDefinitionSource:
    (tmp_path / 'pkg' / 'msg').mkdir(parents=True)
    (tmp_path / 'pkg' / 'srv').mkdir(parents=True)
    (tmp_path / 'pkg' / 'msg' / 'Inner.msg').write_text('float64 x\n')
    (tmp_path / 'pkg' / 'msg' / 'Outer.msg').write_text('Inner a\nint32 b\n')
    (tmp_path / 'pkg' / 'srv' / 'Do.srv').write_text('Inner req\n---\nbool ok\nstring why\n')
    return bag_format.MessageDefinitionSource(lambda package: str(tmp_path / package))


def test_channel_table_follows_the_graph_with_the_recorders_schema(tmp_path):
    definitions = _definitions(tmp_path)
    context = foxglove.Context()
    warnings = []
    table = ChannelTable(context, definitions, warnings.append)
    added, removed = table.update([('/a', 'pkg/msg/Outer'), ('/b', 'pkg/msg/Missing')])
    assert added == [('/a', 'pkg/msg/Outer'), ('/b', 'pkg/msg/Missing')] and removed == []
    schema = table.channel(('/a', 'pkg/msg/Outer')).schema()
    assert schema.encoding == 'ros2msg'
    assert schema.data.decode() == definitions.get_full_text('pkg/msg/Outer')[1] == (
        'Inner a\nint32 b\n\n' + '=' * 80 + '\nMSG: pkg/Inner\nfloat64 x\n')
    assert table.channel(('/b', 'pkg/msg/Missing')).schema() is None
    assert warnings == ['/b: no definition installed for pkg/msg/Missing; served without a '
                        'schema']
    channel_id = table.channel(('/a', 'pkg/msg/Outer')).id()
    assert table.key_of(channel_id) == ('/a', 'pkg/msg/Outer')
    assert table.update([('/a', 'pkg/msg/Outer')]) == ([], [('/b', 'pkg/msg/Missing')])
    assert table.update([('/a', 'pkg/msg/Inner')]) == ([('/a', 'pkg/msg/Inner')],
                                                       [('/a', 'pkg/msg/Outer')])
    assert table.key_of(channel_id) is None
    table.close()
    assert table.keys() == []


def test_service_schema_splits_the_srv_with_dependencies(tmp_path):
    definitions = _definitions(tmp_path)
    request, response = definitions.get_service_texts('pkg/srv/Do')
    assert request == 'Inner req\n\n' + '=' * 80 + '\nMSG: pkg/Inner\nfloat64 x\n'
    assert response == 'bool ok\nstring why\n'
    schema = service_schema(definitions, 'pkg/srv/Do')
    assert schema.request.schema.name == 'pkg/srv/Do_Request'
    assert schema.response.schema.data.decode() == response
    with pytest.raises(bag_format.DefinitionNotFoundError):
        definitions.get_service_texts('pkg/srv/Nope')


def test_subscription_counts_first_and_last_client():
    counts = SubscriptionCounts()
    assert counts.subscribe(1, 10) is True
    assert counts.subscribe(2, 10) is False
    assert counts.unsubscribe(1, 10) is False
    assert counts.unsubscribe(1, 10) is False  # twice: no effect
    assert counts.wanted() == {10}
    assert counts.unsubscribe(2, 10) is True
    assert counts.wanted() == set()


def test_client_publishing_is_allow_listed_and_typed():
    graph = {'/motor_failure/motor_number': 'std_msgs/msg/Int32'}
    publishing = ClientPublishing(['motor_failure/motor_number'], graph.get)
    assert 'not allowed' in publishing.advertise(1, 1, '/rotor_speeds/command', 'cdr',
                                                 'std_msgs/msg/Float64MultiArray')
    assert 'only cdr' in publishing.advertise(1, 1, '/motor_failure/motor_number', 'json',
                                              'std_msgs/msg/Int32')
    assert 'the graph has std_msgs/msg/Int32' in publishing.advertise(
        1, 1, '/motor_failure/motor_number', 'cdr', 'std_msgs/msg/Int64')
    assert publishing.advertise(1, 1, '/motor_failure/motor_number', 'cdr',
                                'std_msgs/Int32') is None  # the ROS 1 style name is accepted
    assert 'already' in publishing.advertise(1, 1, '/motor_failure/motor_number', 'cdr',
                                             'std_msgs/msg/Int32')
    assert publishing.lookup(1, 1) == ('/motor_failure/motor_number', 'std_msgs/msg/Int32')
    publishing.unadvertise(1, 1)
    assert publishing.lookup(1, 1) is None


@pytest.mark.parametrize('change, named', [
    ({'port': 70000}, "'port'"), ({'max_queue': 0}, "'max_queue'"),
    ({'address': ''}, "'address'"), ({'client_publish_topics': ('/a/*',)},
                                     "'client_publish_topics'")])
def test_bad_config_names_the_parameter(change, named):
    with pytest.raises(ValueError, match=named):
        BridgeConfig(**change)


@pytest.mark.parametrize('argument, named', [
    ('port:=70000', "parameter 'port'"), ('max_queue:=0', "parameter 'max_queue'"),
    ("client_publish_topics:=['/a/*']", "parameter 'client_publish_topics'")])
def test_the_node_refuses_a_bad_parameter_naming_it(argument, named):
    result = subprocess.run(
        [sys.executable, '-m', 'birotor_tools.foxglove_bridge', '--ros-args', '-p', argument],
        env=_env(), capture_output=True, text=True, timeout=60)
    assert result.returncode == 2, result.stderr
    assert named in result.stderr


def test_topic_allow_list():
    config = BridgeConfig(topics=('/vehicle/*', 'odometry'), exclude=('/vehicle/trail',))
    assert config.serves('/odometry') and config.serves('/vehicle/markers')
    assert not config.serves('/vehicle/trail') and not config.serves('/clock')
    assert not BridgeConfig().serves('/_hidden/x') and BridgeConfig().serves('/rosout')
    assert allowed('/x', ['*']) and not allowed('/x', ['/y'])


def test_listener_over_a_real_server_counts_subscriptions_and_client_channels(tmp_path):
    """The SDK's server with the bridge's listener, a websockets client: no ROS."""
    context = foxglove.Context()
    table = ChannelTable(context, _definitions(tmp_path))
    table.update([('/a', 'pkg/msg/Outer')])
    counts = SubscriptionCounts()
    published = []
    statuses = []
    listener = BridgeListener(
        table, counts, ClientPublishing(['/cmd'], {'/cmd': 'pkg/msg/Inner'}.get),
        wake=lambda: None, publish=lambda topic, data: published.append((topic, data)) or True,
        status=statuses.append)
    server = foxglove.start_server(port=0, context=context, server_listener=listener,
                                   capabilities=[foxglove.Capability.ClientPublish],
                                   supported_encodings=['cdr'])
    try:
        client = FoxgloveClient(f'ws://127.0.0.1:{server.port}')
        client.wait_for(lambda: client.topic('/a') is not None, 5.0, 'the channel')
        assert client.topic('/a')['schema'] == table.channel(('/a', 'pkg/msg/Outer')) \
            .schema().data.decode()
        client.subscribe('/a')
        wait_until(lambda: counts.wanted() == {client.topic('/a')['id']}, 5.0)
        assert listener.work.get(timeout=1.0) == ('subscribe', client.topic('/a')['id'])
        refused = client.advertise('/other', 'pkg/msg/Inner')
        client.publish(refused, b'\x00\x01\x00\x00')
        ok = client.advertise('/cmd', 'pkg/msg/Inner')
        client.publish(ok, b'\x00\x01\x00\x00' + bytes(8))
        wait_until(lambda: published and listener.client_messages_dropped == 1, 5.0)
        assert published == [('/cmd', b'\x00\x01\x00\x00' + bytes(8))]
        assert statuses and 'not allowed' in statuses[0]
        client.close()  # a vanished client: its subscription is counted out
        wait_until(lambda: counts.wanted() == set(), 5.0)
    finally:
        server.stop()


def test_the_sdk_server_speaks_foxglove_sdk_v1_only():
    """What the README says of viewers: this SDK's server refuses a client that offers only
    the older subprotocol foxglove.websocket.v1 (Lichtblick releases before its
    foxglove.sdk.v1 support), and picks foxglove.sdk.v1 when offered both."""
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect
    server = foxglove.start_server(port=0, context=foxglove.Context())
    try:
        url = f'ws://127.0.0.1:{server.port}'
        with pytest.raises(InvalidStatus):
            connect(url, subprotocols=['foxglove.websocket.v1'], open_timeout=5.0)
        with connect(url, subprotocols=['foxglove.websocket.v1', 'foxglove.sdk.v1'],
                     open_timeout=5.0) as ws:
            assert ws.subprotocol == 'foxglove.sdk.v1'
    finally:
        server.stop()


def wait_until(condition, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, 'timed out'
        time.sleep(0.02)


# ---- the live graph -------------------------------------------------------------------------
DEMO = ROOT / 'ros_ws/scenarios/demo_inflight_failure.yaml'
CASE_A = ROOT / 'ros_ws/scenarios/paper_case_a.yaml'
# What the bridge's presence changes in summary.json besides the wall-clock entries: the
# placement record lists its process, and /rosout has its log lines.
BRIDGE_DEPENDENT = {'cpu_placement', 'messages_recorded'}


def _start(scenario: Path, bags: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, '-m', 'birotor_tools.launcher', str(scenario), '--bags', str(bags),
         '--no-report', *extra], env=_env(), cwd=ROOT, stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True, preexec_fn=reset_signals_in_child)


def _bridge_url(bags: Path, process: subprocess.Popen, timeout_s: float = 60.0) -> str:
    """The bridge's URL from its log in the run directory (it was started with port 0)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for log in bags.glob('*/logs/foxglove_bridge.log'):
            found = re.search(r'ws://127\.0\.0\.1:(\d+)', log.read_text(errors='replace'))
            if found:
                return found.group(0)
        assert process.poll() is None, process.stdout.read()
        time.sleep(0.1)
    raise AssertionError('the bridge did not log its URL')


@contextlib.contextmanager
def _launched(scenario: Path, bags: Path, *extra: str):
    """The launcher running ``scenario``; still running at the end (a failed test): SIGINT,
    so that it stops its nodes (a SIGKILL would leave them running)."""
    process = _start(scenario, bags, *extra)
    try:
        yield process
    finally:
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
            try:
                print(process.communicate(timeout=30.0)[0])
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()


def _finish(process: subprocess.Popen, timeout_s: float = 240.0) -> str:
    out, _ = process.communicate(timeout=timeout_s)
    return out


def _flight(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in NON_DETERMINISTIC | BRIDGE_DEPENDENT}


def _bag_schemas(bags: Path) -> dict[str, tuple[str, str, str]]:
    """topic -> (type, schema encoding, schema text) of the run's bag."""
    (mcap_path,) = bags.glob('*/*.mcap')
    with open(mcap_path, 'rb') as f:
        summary = make_reader(f).get_summary()
    return {c.topic: (summary.schemas[c.schema_id].name, summary.schemas[c.schema_id].encoding,
                      summary.schemas[c.schema_id].data.decode())
            for c in summary.channels.values()}


def _layout_topics() -> set[str]:
    """The topics the committed Foxglove layout shows (3D topics, message paths)."""
    layout = json.loads((ROOT / 'ros_ws/foxglove/birotor_layout.json').read_text())
    topics = set()
    for panel in layout['configById'].values():
        topics |= set(panel.get('topics', {}))
        for path in panel.get('paths', []):
            topics.add(re.match(r'(/[A-Za-z0-9_/]+?)(?:[.{]|$)', path['value']).group(1))
    return topics


def test_live_graph_channels_odometry_clock_and_steering(tmp_path):
    """The demo in lock-step paced at 2x, with the bridge and a client that: receives every
    graph topic with the bag's schema text, decodes odometry, follows the sim time, breaks
    propeller 2 by publishing 2 on motor_failure/motor_number (the simulator applies it: the
    rotor turns red), tells the mode manager through inject_fault (the mode switches), then
    disarms through the disarm service (the run ends)."""
    with _launched(DEMO, tmp_path, '--real-time-factor', '2', '--foxglove', '0') as process, \
            FoxgloveClient(_bridge_url(tmp_path, process)) as client:
        watched = ('/odometry', '/vehicle/markers', '/flight_mode', '/clock')
        client.wait_for(lambda: all(client.topic(t) for t in watched)
                        and {'/inject_fault', '/disarm'} <= set(client.services), 30.0,
                        'the graph')
        assert client.server_info['capabilities'] == ['clientPublish', 'services', 'time']
        for topic in watched:
            client.subscribe(topic)
        client.wait_for(lambda: len(client.messages['/odometry']) >= 20, 30.0, 'odometry')
        odometry = decoder(client.topic('/odometry'))
        samples = [odometry(payload) for _, payload, _ in client.messages['/odometry']]
        for sample in samples:  # hovering at 1.5 m before the leg, in odom
            assert sample.header.frame_id == 'odom' and sample.child_frame_id == 'base_link'
            assert abs(sample.pose.pose.position.z - 1.5) < 0.2
            q = sample.pose.pose.orientation
            assert abs(q.x ** 2 + q.y ** 2 + q.z ** 2 + q.w ** 2 - 1.0) < 1e-6
        stamps = [s.header.stamp.sec * 10 ** 9 + s.header.stamp.nanosec for s in samples]
        assert stamps == sorted(stamps) and stamps[-1] > stamps[0]
        # log time = sim time, and the server time follows /clock
        pairs = [(log, stamp) for (log, _, _), stamp in
                 zip(client.messages['/odometry'], stamps, strict=True)]
        assert all(abs(log - stamp) <= 20_000_000 for log, stamp in pairs), pairs
        client.wait_for(lambda: client.time_ns and client.time_ns > stamps[-1], 10.0, 'time')

        # Break propeller 2 at about t = 2 s (before the scenario's own fault at 7 s).
        client.wait_for(lambda: client.time_ns > 2_000_000_000, 30.0, 't = 2 s')
        trigger = client.advertise('/motor_failure/motor_number', 'std_msgs/msg/Int32')
        client.publish(trigger, encoder('std_msgs/msg/Int32', 'int32 data')({'data': 2}))
        service = client.services['/inject_fault']
        request = encoder(service['request']['schemaName'], service['request']['schema'])
        response = generate_dynamic(service['response']['schemaName'],
                                    service['response']['schema'])[
            service['response']['schemaName']]
        answer = response(client.call('/inject_fault', request(
            {'motor': 2, 'effectiveness': 0.0, 'delay': 0.0})))
        assert answer.accepted, answer.message
        failed_at = client.time_ns
        markers = decoder(client.topic('/vehicle/markers'))
        mode = decoder(client.topic('/flight_mode'))

        def rotor_2_red() -> bool:
            for log, payload, _ in client.messages['/vehicle/markers']:
                rotor = markers(payload).markers[1 + 3]  # arm, rotor, label per motor
                if log > failed_at and rotor.color.r > 0.8 and rotor.color.g < 0.2:
                    return True
            return False

        client.wait_for(rotor_2_red, 20.0, 'rotor 2 drawn failed')
        client.wait_for(lambda: any(
            mode(p).mode == 2 and log < 6_000_000_000
            for log, p, _ in client.messages['/flight_mode']), 20.0, 'EMERGENCY_LANDING')
        # The operator's kill switch, from Foxglove too: DISARMED (reason OPERATOR) at once.
        disarm = client.services['/disarm']
        disarmed = generate_dynamic(disarm['response']['schemaName'],
                                    disarm['response']['schema'])[
            disarm['response']['schemaName']](client.call('/disarm', encoder(
                disarm['request']['schemaName'], disarm['request']['schema'])({})))
        assert disarmed.accepted and 'DISARMED from EMERGENCY_LANDING' in disarmed.message
        client.wait_for(lambda: any(
            mode(p).mode == 4 and mode(p).reason == 7
            for _, p, _ in client.messages['/flight_mode']), 20.0, 'DISARMED by the operator')
        topics = {c['topic']: c for c in client.channels.values()}
        client.close()
        out = _finish(process)
    assert 'foxglove_bridge' in out, out
    bag = _bag_schemas(tmp_path)
    # every recorded topic is advertised, with the bag's type, encoding and schema text
    for name, (type_name, encoding, text) in bag.items():
        assert name in topics, f'{name} not advertised'
        assert topics[name]['schemaName'] == type_name
        assert topics[name]['schemaEncoding'] == encoding
        assert topics[name]['schema'] == text, name
        assert topics[name]['encoding'] == 'cdr'
    # paced: at most 2x real time while stepping (the lock-step graph alone runs faster)
    assert _summary(tmp_path)['stepping_real_time_factor'] <= 2.1
    # the committed layout's topics are all served live, with the types it reads
    assert _layout_topics() <= set(topics)
    (run_dir,) = [p for p in tmp_path.iterdir() if p.is_dir()]
    log = (run_dir / 'logs' / 'simulator.log').read_text()
    assert 'motor 2 propeller lost at t = ' in log
    assert 'inject_fault(motor 2, effectiveness 0, delay 0 s): accepted' in \
        (run_dir / 'logs' / 'mode_manager.log').read_text()
    bridge_log = (run_dir / 'logs' / 'foxglove_bridge.log').read_text()
    assert re.search(r'\d+ messages handed to clients, 1 client messages published '
                     r'\(0 refused\)', bridge_log), bridge_log


def test_a_slow_then_vanished_client_leaves_the_lockstep_numbers_unchanged(tmp_path):
    """Case A at full lock-step speed without the bridge, then with it and a client that
    subscribes to every topic, stops reading (its queue overflows) and disconnects mid-run:
    the same summary (every flight number), nothing lost in the bag."""
    reference = _start(CASE_A, tmp_path / 'plain')
    out = _finish(reference)
    assert reference.returncode == 0, out
    with _launched(CASE_A, tmp_path / 'bridged', '--foxglove', '0') as process, \
            FoxgloveClient(_bridge_url(tmp_path / 'bridged', process)) as client:
        client.wait_for(lambda: client.topic('/odometry') and client.topic('/controller/state'),
                        30.0, 'the graph')
        for channel in list(client.channels.values()):
            client.subscribe(channel['topic'])
        client.wait_for(lambda: client.time_ns and client.time_ns > 3_000_000_000, 60.0,
                        't = 3 s')
        time.sleep(2.0)  # not reading: the bridge's queue for this client fills and drops
        client.vanish()  # without a close handshake
        out = _finish(process)
    assert process.returncode == 0, out
    plain, bridged = _summary(tmp_path / 'plain'), _summary(tmp_path / 'bridged')
    assert _flight(bridged) == _flight(plain)
    assert bridged['messages_dropped'] == 0
    assert re.search(r'foxglove_bridge \d+\.\d s', out), out


def test_a_bag_played_with_its_clock_replays_live(tmp_path):
    """play BAG (publish_clock) feeds the bridge: the client sees the bag's topics with their
    schemas, the bag's messages at their log (sim) times, and the server time follows."""
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message

    from birotor_tools.bag_format import qos_dict
    from birotor_tools.bag_writer import BagWriter
    t0_ns, period_ns, count = 40_000_000_000, 20_000_000, 50
    bag = tmp_path / 'bag'
    writer = BagWriter(str(bag))
    writer.add_topic('/odometry', 'nav_msgs/msg/Odometry', [qos_dict()])
    for i in range(count):
        message = Odometry()
        message.pose.pose.position.x = float(i)
        writer.write('/odometry', serialize_message(message), t0_ns + i * period_ns)
    writer.close()
    env = _env()
    log = tmp_path / 'bridge.log'
    with open(log, 'w') as out:
        bridge = subprocess.Popen(
            [sys.executable, '-m', 'birotor_tools.foxglove_bridge', '--ros-args', '-p',
             'port:=0', '-p', 'discovery_period_s:=0.2'], stdout=out,
            stderr=subprocess.STDOUT, env=env, preexec_fn=reset_signals_in_child)
    player = subprocess.Popen(
        [sys.executable, '-m', 'birotor_tools.play_node', str(bag), '--ros-args', '-p',
         'publish_clock:=true', '-p', "wait_for_subscribers:=['/odometry']", '-p',
         'wait_timeout:=30.0'], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        text=True, preexec_fn=reset_signals_in_child)
    client = None
    try:
        deadline = time.monotonic() + 30.0
        while not (url := re.search(r'ws://127\.0\.0\.1:\d+', log.read_text())):
            assert time.monotonic() < deadline and bridge.poll() is None, log.read_text()
            time.sleep(0.1)
        client = FoxgloveClient(url.group(0))
        client.wait_for(lambda: client.topic('/odometry') and client.topic('/clock'), 30.0,
                        "the player's topics")
        assert client.topic('/odometry')['schema'] == \
            bag_format.MessageDefinitionSource().get_full_text('nav_msgs/msg/Odometry')[1]
        client.subscribe('/odometry')
        client.wait_for(lambda: len(client.messages['/odometry']) >= count - 5, 30.0,
                        'the replayed odometry')
        out, _ = player.communicate(timeout=30.0)
        assert player.returncode == 0, out
        odometry = decoder(client.topic('/odometry'))
        for log_time, payload, _ in client.messages['/odometry']:
            index = round(odometry(payload).pose.pose.position.x)
            assert abs(log_time - (t0_ns + index * period_ns)) <= 2 * period_ns
        assert t0_ns <= client.time_ns <= t0_ns + count * period_ns
    finally:
        if client is not None:
            client.close()
        for process in (player, bridge):
            if process.poll() is None:
                process.send_signal(signal.SIGINT)
                process.wait(timeout=20.0)
    assert bridge.returncode == 0, log.read_text()
