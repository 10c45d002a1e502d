"""node_support without DDS: the SetParameters request and the reading of its response."""

import pytest
from rcl_interfaces.msg import ParameterType, SetParametersResult
from rcl_interfaces.srv import SetParameters
from rclpy.task import Future

from birotor_node_kit.node_support import (
    call_service,
    set_parameters_refusal,
    set_parameters_request,
)
from birotor_node_kit.parameters import ParameterSpec


def test_set_parameters_request_carries_each_value_with_its_type():
    request = set_parameters_request({'paused': False, 'seed': 3, 'rate_hz': 2.5})
    by_name = {p.name: p.value for p in request.parameters}
    assert list(by_name) == ['paused', 'seed', 'rate_hz']
    assert by_name['paused'].type == ParameterType.PARAMETER_BOOL
    assert by_name['paused'].bool_value is False
    assert by_name['seed'].type == ParameterType.PARAMETER_INTEGER
    assert by_name['seed'].integer_value == 3
    assert by_name['rate_hz'].type == ParameterType.PARAMETER_DOUBLE
    assert by_name['rate_hz'].double_value == 2.5


def test_set_parameters_refusal_is_none_only_when_every_value_was_taken():
    taken = SetParameters.Response(results=[SetParametersResult(successful=True)] * 2)
    assert set_parameters_refusal(taken) is None
    refused = SetParameters.Response(results=[
        SetParametersResult(successful=True),
        SetParametersResult(successful=False, reason='not now'),
        SetParametersResult(successful=False)])
    assert set_parameters_refusal(refused) == 'not now; refused'
    assert set_parameters_refusal(None) == 'no response'


def test_parameters_are_read_only_unless_a_node_handles_them_at_run_time():
    assert ParameterSpec('seed', 0, 'noise seed').descriptor().read_only is True
    assert ParameterSpec('paused', False, 'hold', read_only=False).descriptor().read_only is False


class _FakeClient:
    """A service client whose service shows up after `ready_after` spins and answers at once
    (answer=True) or never."""

    srv_name = '/node/service'

    def __init__(self, ready_after: int, answer: bool = True) -> None:
        self.spins, self.ready_after, self.answer, self.requests = 0, ready_after, answer, []

    def service_is_ready(self) -> bool:
        return self.spins >= self.ready_after

    def call_async(self, request) -> Future:
        self.requests.append(request)
        future = Future()
        if self.answer:
            future.set_result(('response to', request))
        return future


def test_call_service_waits_for_the_service_then_returns_the_answer():
    client = _FakeClient(ready_after=3)
    spin = lambda: setattr(client, 'spins', client.spins + 1)  # noqa: E731
    assert call_service(client, 'req', spin, timeout_s=5.0) == ('response to', 'req')
    assert client.spins == 3 and client.requests == ['req']


@pytest.mark.parametrize('client, what', [
    (_FakeClient(ready_after=10**9), 'service /node/service'),
    (_FakeClient(ready_after=0, answer=False), 'the answer of /node/service')])
def test_call_service_times_out_saying_which_wait(client, what):
    with pytest.raises(TimeoutError, match=f'^timed out after 0.05 s waiting for {what}$'):
        call_service(client, 'req', lambda: None, timeout_s=0.05)


def test_call_service_check_can_end_the_wait():
    def check():
        raise RuntimeError('the node died')
    with pytest.raises(RuntimeError, match='the node died'):
        call_service(_FakeClient(ready_after=10**9), 'req', lambda: None, 5.0, check=check)


def test_overrides_nobody_declares_are_named_with_a_close_match():
    """rclpy ignores an override no one declares; the check names it (vehicle file names and
    rclpy's own are accepted), with the declared name it was probably meant to be."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from birotor_node_kit.node_support import refuse_unknown_overrides, unknown_overrides
    from birotor_node_kit.parameters import ParameterError
    context = Context()
    rclpy.init(context=context)
    try:
        node = Node('override_check', context=context, parameter_overrides=[
            Parameter('touchdown_height_m', value=0.1), Parameter('touchdown_heigth_m', value=0.1),
            Parameter('vehicle.mass_kg', value=1.0), Parameter('use_sim_time', value=True),
            Parameter('qos_overrides./odometry.subscription.depth', value=5)])
        node.declare_parameter('touchdown_height_m', 0.05)
        assert unknown_overrides(node, {'vehicle.mass_kg'}) == ['touchdown_heigth_m']
        assert unknown_overrides(node) == ['touchdown_heigth_m', 'vehicle.mass_kg']
        with pytest.raises(ParameterError, match=(
                r"node 'override_check': 'touchdown_heigth_m' \(did you mean "
                r"'touchdown_height_m'\?\)")):
            refuse_unknown_overrides([node])
        other = Node('composed_with_it', context=context)
        other.declare_parameter('touchdown_heigth_m', 0.1)  # a name of another node
        refuse_unknown_overrides([node, other])
        other.destroy_node()
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
