"""The controller node's step (controller_core.py), without ROS."""

import numpy as np
import pytest

from birotor_control.controller_core import (
    INPUT_HISTORY_PERIODS,
    ControllerCore,
    StepInputs,
    controller_state_fields,
)
from birotor_control.controller_parameters import PARAMETERS, supervisor_from_parameters
from birotor_control.supervisor import InputStatus, LawId
from birotor_msgs_py.samples import (
    FlightModeSample,
    odometry_sample_from_fields,
    setpoint_sample_from_fields,
)
from birotor_node_kit.parameters import ParameterError, resolve_parameters

PERIOD_NS = 10_000_000
ZERO = (0.0, 0.0, 0.0)


def _core(**overrides) -> ControllerCore:
    values = resolve_parameters(PARAMETERS, overrides)
    _model, supervisor = supervisor_from_parameters(values)
    return ControllerCore(supervisor, values['control_period_s'], values['max_position_jump_m'])


def _odometry(stamp_ns: int, position=(0.0, 0.0, 1.0)):
    return odometry_sample_from_fields(stamp_ns, position, (1.0, 0.0, 0.0, 0.0), ZERO, ZERO)


def _setpoint(stamp_ns: int, position=(0.0, 0.0, 1.0)):
    return setpoint_sample_from_fields(stamp_ns, 'odom', [position, ZERO, ZERO, ZERO, ZERO],
                                       0.0, 0, 0)


def test_a_nominal_step_hovers_and_fills_the_controller_state():
    core = _core()
    mode = FlightModeSample(0, 0, 0, (False,) * 4)
    step = core.step(0, _odometry(0), _setpoint(0, (0.0, 0.0, 1.1)), mode, InputStatus.OK)
    assert step.refusal is None and step.result.law == LawId.NOMINAL
    assert np.all(step.result.rotor_speeds_rad_s > 300.0)
    fields = controller_state_fields(0, step.result, step.compute_s)
    assert fields['position_error.z'] == pytest.approx(0.1)
    assert fields['position_error_norm'] == pytest.approx(0.1)
    assert fields['law'] == int(LawId.NOMINAL) and fields['header.frame_id'] == 'odom'


def test_without_a_mode_nothing_flies_and_without_a_setpoint_the_step_holds():
    core = _core()
    assert not core.step(0, _odometry(0), _setpoint(0), None, InputStatus.OK).result \
        .rotor_speeds_rad_s.any()
    mode = FlightModeSample(0, 0, 0, (False,) * 4)
    held = core.step(0, _odometry(0), None, mode, InputStatus.OK).result
    assert held.input_status == InputStatus.SETPOINT_STALE and held.holding


def test_an_odometry_jump_is_refused_and_the_limit_grows_with_the_gap():
    core = _core()
    assert core.check_odometry(_odometry(0)) is None
    assert core.check_odometry(_odometry(PERIOD_NS, (0.6, 0.0, 1.0))) == (
        'position jumped 0.600 m in 1.0 period(s) (limit 0.500 m per period)')
    assert core.check_odometry(_odometry(2 * PERIOD_NS, (0.6, 0.0, 1.0))) is None


def test_a_bad_gain_is_refused_naming_it():
    with pytest.raises(ParameterError, match='emergency_law'):
        _core(emergency_law='pid')


def test_step_inputs_take_the_step_stamp_else_the_latest_older_and_drop_the_old():
    """StepInputs: exact stamp first, else the newest older one; an input arriving out of
    order is sorted in; those more than INPUT_HISTORY_PERIODS before the stamp just added
    are dropped, and only those."""
    period_ns = 10_000_000
    inputs = StepInputs(0.01)
    for k in (0, 1, 2, 5):
        inputs.add(k * period_ns, f'k{k}')
    inputs.add(4 * period_ns, 'k4')  # late
    assert list(inputs) == [0, period_ns, 2 * period_ns, 4 * period_ns, 5 * period_ns]
    assert inputs.latest(2 * period_ns) == 'k2' and inputs.latest(3 * period_ns) == 'k2'
    assert inputs.latest(-1) is None and 3 * period_ns not in inputs
    inputs.add(5 * period_ns, 'k5 again')
    assert inputs.latest(6 * period_ns) == 'k5 again' and len(inputs) == 5
    inputs.add((INPUT_HISTORY_PERIODS + 2) * period_ns, 'new')
    assert list(inputs) == [2 * period_ns, 4 * period_ns, 5 * period_ns,
                            (INPUT_HISTORY_PERIODS + 2) * period_ns]
