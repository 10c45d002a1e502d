"""birotor_node_kit.validation: what is refused, and that the message names the field."""

from dataclasses import dataclass
import math

import numpy as np
import pytest

from birotor_node_kit.validation import (
    check_non_negative,
    check_positive,
    check_range,
    check_real,
    check_real_tuple,
    finite_positive,
    from_mapping,
)


@pytest.mark.parametrize('value', [True, 'x', None, math.nan, math.inf, -1.0, 0.0])
def test_check_positive_refuses_with_the_name_and_the_range(value):
    with pytest.raises(ValueError, match=r'^mass_kg must be finite and > 0 \(range \(0, inf\)\), '
                                         'got '):
        check_positive('mass_kg', value)


def test_accepted_values_come_back_as_floats():
    assert check_positive('m', 2) == 2.0 and type(check_positive('m', np.float32(2))) is float
    assert check_non_negative('c', 0) == 0.0
    assert check_range('tilt', 0.5, 1e-3, 1.4) == 0.5
    with pytest.raises(ValueError, match=r'tilt must be in \[0.001, 1.4\], got 1.5'):
        check_range('tilt', 1.5, 1e-3, 1.4)


def test_infinity_only_where_allowed():
    with pytest.raises(ValueError, match='limit'):
        check_real('limit', math.inf, '> 0 (inf = off)', lambda v: v > 0.0)
    assert check_real('limit', math.inf, '> 0 (inf = off)', lambda v: v > 0.0,
                      allow_inf=True) == math.inf


def test_a_tuple_names_the_bad_entry():
    assert check_real_tuple('inertia', [1, 2.5, 3], 3, '> 0', finite_positive) == (1.0, 2.5, 3.0)
    with pytest.raises(ValueError, match=r'^inertia\[1\] must be > 0, got -2'):
        check_real_tuple('inertia', (1.0, -2, 3.0), 3, '> 0', finite_positive)
    with pytest.raises(ValueError, match='inertia must be a sequence of 3 numbers'):
        check_real_tuple('inertia', (1.0, 2.0), 3, '> 0', finite_positive)


@dataclass(frozen=True)
class _Config:
    gain: float = 1.0
    axes: tuple[float, float] = (0.0, 0.0)


def test_from_mapping_builds_and_names_unknown_keys():
    config = from_mapping(_Config, {'gain': 2, 'axes': [1, 2], 'sim_only': 5}, 'test',
                          frozenset({'sim_only'}))
    assert config == _Config(2, (1.0, 2.0)) and type(config.axes[0]) is float
    with pytest.raises(ValueError, match=r"unknown test parameter\(s\) \['gian'\] "
                                         r"\(known: \['axes', 'gain'\]\)"):
        from_mapping(_Config, {'gian': 2}, 'test')
