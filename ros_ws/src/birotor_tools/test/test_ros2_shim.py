"""The minimal `ros2` (ros2_shim) over real DDS: param get / set against a paused simulator."""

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
