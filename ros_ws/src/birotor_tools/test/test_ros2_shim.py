"""The minimal `ros2` (ros2_shim) over real DDS, against a simulator: param get / set (a
paused one), topic list / echo / hz (one in real time)."""

import re
import signal
import subprocess
import sys

from birotor_msgs_py.testing import NodeProcess, child_environment


def ros2(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'birotor_tools.ros2_shim', *args],
                          env=child_environment(), capture_output=True, text=True, timeout=60)


def test_param_get_and_set_release_a_paused_simulator_and_report_a_refusal():
    parameters = {'lockstep': True, 'paused': True, 'lockstep_timeout_s': 30.0}
    with NodeProcess('birotor_sim', 'simulator', parameters) as sim:
        sim.wait_for_output('ready:')
        got = ros2('param', 'get', '/simulator', 'paused')
        assert (got.returncode, got.stdout.strip()) == (0, 'Boolean value is: True'), got.stderr
        assert ros2('param', 'get', 'simulator', 'physics_dt_s').stdout.strip() == \
            'Double value is: 0.001'
        unknown = ros2('param', 'get', '/simulator', 'no_such_parameter')
        assert unknown.returncode == 1
        assert "parameter 'no_such_parameter' is not set" in unknown.stderr

        released = ros2('param', 'set', '/simulator', 'paused', 'false')
        assert (released.returncode, released.stdout.strip()) == (0, 'Set parameter successful')
        sim.wait_for_output('simulation started')
        refused = ros2('param', 'set', '/simulator', 'paused', 'true')
        assert refused.returncode == 1
        assert refused.stdout.startswith('Setting parameter failed: the simulation is running')
        # A parameter read at start-up only is refused at run time, not accepted and ignored.
        start_up_only = ros2('param', 'set', '/simulator', 'physics_dt_s', '0.002')
        assert start_up_only.returncode == 1
        assert start_up_only.stdout.strip() == \
            'Setting parameter failed: Trying to set a read-only parameter: physics_dt_s.'
        wrong_type = ros2('param', 'set', '/simulator', 'paused', '3')
        assert wrong_type.returncode == 1 and 'Setting parameter failed' in wrong_type.stdout
        sim.assert_exit(0, sim.stop())


def test_param_of_a_missing_node_is_a_clear_error():
    missing = ros2('param', 'get', '/no_such_node', 'x')
    assert missing.returncode == 1
    assert "ros2: no node '/no_such_node'" in missing.stderr
    usage = ros2('param')
    assert usage.returncode == 2


def test_topic_list_echo_and_hz_on_a_simulator_in_real_time():
    with NodeProcess('birotor_sim', 'simulator', {'lockstep': False}) as sim:
        sim.wait_for_output('simulation started')
        listed = ros2('topic', 'list', '-t')
        assert listed.returncode == 0, listed.stderr
        assert '/odometry [nav_msgs/msg/Odometry]' in listed.stdout.splitlines()
        assert '/clock [rosgraph_msgs/msg/Clock]' in listed.stdout.splitlines()

        echoed = ros2('topic', 'echo', '/odometry', '--once', '--no-arr')
        assert echoed.returncode == 0, echoed.stderr
        lines = echoed.stdout.splitlines()
        assert lines[-1] == '---' and lines.count('---') == 1
        assert 'header:' in lines and '  frame_id: odom' in lines
        assert 'child_frame_id: base_link' in lines  # bare, as ros2cli prints strings

        hz = subprocess.Popen([sys.executable, '-m', 'birotor_tools.ros2_shim', 'topic', 'hz',
                               '/clock', '--window', '50'], env=child_environment(),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            first = ''
            while 'average rate' not in first:
                first = hz.stdout.readline()
                assert first, hz.stderr.read()
            details = hz.stdout.readline()
            hz.send_signal(signal.SIGINT)
            _, stderr = hz.communicate(timeout=20)
        finally:
            if hz.poll() is None:
                hz.kill()
        rate = float(re.match(r'average rate: ([0-9.]+)', first).group(1))
        assert 20.0 < rate < 500.0  # the simulator's 100 Hz at 1x, with room for a busy machine
        assert 'window:' in details
        assert hz.returncode == 0 and 'Traceback' not in stderr, stderr
        sim.assert_exit(0, sim.stop())


def test_service_call_injects_a_fault_into_a_mode_manager():
    # The README's example, as pasted: the request and the mode manager's answer are printed.
    with NodeProcess('birotor_control', 'mode_manager') as manager:
        manager.wait_for_output('ready:')
        called = ros2('service', 'call', '/inject_fault', 'birotor_msgs/srv/InjectFault',
                      '{motor: 2, effectiveness: 0.0, delay: 0.0}')
        assert called.returncode == 0, called.stderr
        assert 'requester: making request: birotor_msgs.srv.InjectFault_Request(motor=2, ' \
            'effectiveness=0.0, delay=0.0)' in called.stdout
        assert 'response:\nbirotor_msgs.srv.InjectFault_Response(accepted=True' in called.stdout
        manager.wait_for_output('inject_fault(motor 2, effectiveness 0, delay 0 s)')
        # A field the type does not have, or a value it cannot take: one line naming it, and
        # nothing is sent.
        typo = ros2('service', 'call', '/inject_fault', 'birotor_msgs/srv/InjectFault',
                    '{motr: 2}')
        assert typo.returncode == 1 and typo.stderr.splitlines() == [
            "ros2: motr: InjectFault_Request has no field 'motr' (fields: motor, "
            'effectiveness, delay)']
        wide = ros2('service', 'call', '/inject_fault', 'birotor_msgs/InjectFault',
                    '{motor: 300}')
        assert wide.returncode == 1
        assert wide.stderr.strip() == 'ros2: motor: uint8 takes an integer in [0, 255], got 300'
        unknown = ros2('service', 'call', '/inject_fault', 'birotor_msgs/srv/NoSuch')
        assert unknown.returncode == 1 and "srv type 'birotor_msgs/srv/NoSuch' not found" in \
            unknown.stderr
        assert manager.stdout().count('inject_fault(') + manager.stderr().count(
            'inject_fault(') == 1
        manager.assert_exit(0, manager.stop())


def test_topic_pub_once_and_times_reach_a_subscriber():
    from std_msgs.msg import Int32

    from birotor_msgs.msg import FlightMode
    from birotor_msgs_py import topics
    from birotor_msgs_py.testing import RosTestNode
    with RosTestNode('pub_listener') as ros:
        numbers = ros.collect(Int32, '/motor_failure/motor_number', 10)
        # a latched subscription (the mode heartbeat's QoS) matches only a latched publisher
        modes = ros.collect(FlightMode, topics.FLIGHT_MODE, topics.QOS_LATCHED_STREAM)
        ros.executor.spin_once(timeout_sec=0.1)
        once = subprocess.Popen([sys.executable, '-m', 'birotor_tools.ros2_shim', 'topic',
                                 'pub', '--once', '/motor_failure/motor_number',
                                 'std_msgs/msg/Int32', '{data: 2}'], env=child_environment(),
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        ros.wait_for(lambda: len(numbers) == 1, 30.0, 'the --once message')
        out, err = once.communicate(timeout=30)
        assert once.returncode == 0, err
        assert numbers[0].data == 2
        assert 'publishing #1: std_msgs.msg.Int32(data=2)' in out
        three = subprocess.Popen([sys.executable, '-m', 'birotor_tools.ros2_shim', 'topic',
                                  'pub', '-t', '3', '-r', '20', '/flight_mode',
                                  'birotor_msgs/msg/FlightMode', '{mode: 2, failed_motor: 2}'],
                                 env=child_environment(), stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True)
        ros.wait_for(lambda: len(modes) == 3, 30.0, 'three heartbeats')
        _, err = three.communicate(timeout=30)
        assert three.returncode == 0, err
        assert [(m.mode, m.failed_motor) for m in modes] == [(2, 2)] * 3
    bad = ros2('topic', 'pub', '--once', '/x', 'std_msgs/msg/Int32', '{data: 2.5}')
    assert bad.returncode == 1
    assert bad.stderr.strip() == 'ros2: data: int32 takes an integer in [-2147483648, ' \
        '2147483647], got 2.5'


def test_echo_prints_yaml_with_constant_names_and_ends_quietly_in_a_pipe():
    import yaml
    with NodeProcess('birotor_sim', 'simulator', {'lockstep': False}) as sim:
        sim.wait_for_output('simulation started')
        # an array of messages (MarkerArray) is valid YAML, as ros2cli prints it
        markers = ros2('topic', 'echo', '/vehicle/markers', '--once')
        assert markers.returncode == 0, markers.stderr
        (document, end) = list(yaml.safe_load_all(markers.stdout))
        assert end is None and len(document['markers']) >= 4
        assert {'header', 'ns', 'id', 'pose', 'color'} <= set(document['markers'][0])
        # `| head`: the reader goes away; no BrokenPipeError traceback
        echo = subprocess.Popen(
            f'{sys.executable} -m birotor_tools.ros2_shim topic echo /odometry | head -3',
            shell=True, env=child_environment(), stdout=subprocess.PIPE,
            stderr=subprocess.PIPE, text=True)
        out, err = echo.communicate(timeout=60)
        assert out.splitlines() == ['header:', '  stamp:', out.splitlines()[2]]
        assert 'Traceback' not in err and 'BrokenPipe' not in err, err
        sim.assert_exit(0, sim.stop())
    # the constant's name as a comment after the number: still YAML, still the number
    publisher = subprocess.Popen(
        [sys.executable, '-m', 'birotor_tools.ros2_shim', 'topic', 'pub', '-r', '20',
         '/flight_mode', 'birotor_msgs/msg/FlightMode', '{mode: 2, reason: 2}'],
        env=child_environment(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        echoed = ros2('topic', 'echo', '/flight_mode', '--once')
    finally:
        publisher.send_signal(signal.SIGINT)
        _, err = publisher.communicate(timeout=20)
    assert echoed.returncode == 0, echoed.stderr
    lines = echoed.stdout.splitlines()
    assert 'mode: 2  # MODE_EMERGENCY_LANDING' in lines
    assert 'failed_motor: 0  # MOTOR_NONE' in lines
    assert 'reason: 2  # REASON_LAW_SWITCHED' in lines
    assert yaml.safe_load(echoed.stdout.split('---')[0])['mode'] == 2
    assert publisher.returncode == 0 and 'Traceback' not in err, err
