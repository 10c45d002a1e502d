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
