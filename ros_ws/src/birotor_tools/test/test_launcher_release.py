"""The launcher's start gate over real DDS: a refused release and a missing simulator fail the
run with a message that says why (the normal release is in every end-to-end run)."""

from __future__ import annotations

import threading

import pytest
from rcl_interfaces.msg import SetParametersResult
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

from birotor_testing import ensure_test_environment
from birotor_tools.run_monitor import Monitor
from birotor_tools.start_gate import release_simulator
from birotor_tools.supervision import LaunchError


@pytest.fixture
def monitor():
    ensure_test_environment()
    launcher = Monitor()
    yield launcher
    launcher.close()


def test_a_refused_release_is_a_launch_error_with_the_reason(monitor):
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node('simulator', context=context)
    node.declare_parameter('paused', True)
    node.add_on_set_parameters_callback(
        lambda _parameters: SetParametersResult(successful=False, reason='not today'))
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        with pytest.raises(LaunchError, match='^the simulator refused to start: not today$'):
            release_simulator(monitor, [], timeout_s=20.0)
        assert node.get_parameter('paused').value is True
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
        spinner.join(5.0)


def test_no_simulator_times_out_naming_its_service(monitor):
    with pytest.raises(LaunchError, match='^timed out after 1 s waiting for service '
                                          r'/simulator/set_parameters \(the simulator'):
        release_simulator(monitor, [], timeout_s=1.0)
