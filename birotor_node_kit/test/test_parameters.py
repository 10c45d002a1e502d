"""Parameter tables without ROS: resolve_parameters applies the nodes' coercion and checks."""

import pytest

from birotor_node_kit.parameters import ParameterError, ParameterSpec, resolve_parameters

TABLE = (
    ParameterSpec('period_s', 0.01, 'a period', 's', 1e-3, 0.1),
    ParameterSpec('count', 2, 'a count', '', 1, 10),
    ParameterSpec('law', 'paper', 'a choice', choices=('paper', 'momentum')),
    ParameterSpec('point_m', [0.0, 0.0, 0.0], 'a point', 'm', -1.0, 1.0, length=3),
    ParameterSpec('on', True, 'a switch'),
)


def test_defaults_and_overrides():
    assert resolve_parameters(TABLE, {}) == {'period_s': 0.01, 'count': 2, 'law': 'paper',
                                             'point_m': [0.0, 0.0, 0.0], 'on': True}
    values = resolve_parameters(TABLE, {'period_s': 0.02, 'law': 'momentum', 'on': False,
                                        'point_m': (0.5, 0, -1)})
    assert values['period_s'] == 0.02 and values['law'] == 'momentum' and not values['on']
    assert values['point_m'] == [0.5, 0.0, -1.0]


def test_an_integer_where_a_float_is_declared_becomes_a_float():
    # YAML writes 1 for 1.0; the nodes accept it (declare_parameters) and so does this
    value = resolve_parameters((ParameterSpec('gain', 0.5, 'a gain', '', 0.0, 10.0),),
                               {'gain': 2})['gain']
    assert value == 2.0 and isinstance(value, float)


@pytest.mark.parametrize(('overrides', 'message'), [
    ({'period_s': 0.5}, "parameter 'period_s' = 0.5 is out of range; valid: in [0.001, 0.1]"),
    ({'count': 11}, "'count' = 11 is out of range"),
    ({'count': 2.5}, "parameter 'count' has the wrong type"),
    ({'law': 'pid'}, "parameter 'law' = 'pid'; valid: one of 'paper', 'momentum'"),
    ({'point_m': [0.0, 0.0]}, "parameter 'point_m' has 2 elements; valid: in [-1, 1], 3 "),
    ({'point_m': [0.0, 0.0, 2.0]}, "'point_m' = [0.0, 0.0, 2.0] is out of range"),
    ({'on': 1}, "parameter 'on' has the wrong type"),
    ({'period_s': float('nan')}, "'period_s' = nan is not finite"),
    ({'perod_s': 0.01, 'cuont': 1}, "unknown parameter(s) 'cuont', 'perod_s' (known: count, "),
])
def test_bad_values_are_refused_with_their_name(overrides, message):
    with pytest.raises(ParameterError) as error:
        resolve_parameters(TABLE, overrides)
    assert message in str(error.value)
