"""node_support without DDS: the SetParameters request and the reading of its response."""

from rcl_interfaces.msg import ParameterType, SetParametersResult
from rcl_interfaces.srv import SetParameters

from birotor_msgs_py.node_support import (
    ParameterSpec,
    set_parameters_refusal,
    set_parameters_request,
)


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
