"""The law selection and the no-valid-state fallback of FlightControlSupervisor (no ROS)."""

import numpy as np
import pytest

from birotor_control.frames import paper_reference_from_rep103, paper_state_from_rep103
from birotor_control.mode_manager import FlightModeId
from birotor_control.params import BirotorGains, ModelParams, NominalGains
from birotor_control.supervisor import FlightControlSupervisor, InputStatus, LawId, ModeInput

MODEL = ModelParams()
HOVER_STATE = paper_state_from_rep103([0.0, 0.0, 1.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0],
                                      [0.0, 0.0, 0.0])
HOVER_REFERENCE = paper_reference_from_rep103([0.0, 0.0, 1.0], [0.0] * 3, [0.0] * 3, [0.0] * 3)
NOMINAL = ModeInput(FlightModeId.NOMINAL)
EMERGENCY_2 = ModeInput(FlightModeId.EMERGENCY_LANDING, 2, (False, True, False, True))


def make(**kwargs) -> FlightControlSupervisor:
    return FlightControlSupervisor(MODEL, BirotorGains(), NominalGains(), **kwargs)


def test_nominal_hover_commands_the_hover_speed_on_all_rotors():
    result = make().step(0.0, HOVER_STATE, HOVER_REFERENCE, 0.0, NOMINAL)
    hover = np.sqrt(MODEL.mass_kg * MODEL.gravity_mps2 / (4 * MODEL.thrust_coefficient))
    assert result.law == LawId.NOMINAL
    np.testing.assert_allclose(result.rotor_speeds_rad_s, hover, rtol=1e-3)


def test_emergency_mode_runs_the_birotor_law_with_the_pair_off():
    supervisor = make()
    result = supervisor.step(0.0, HOVER_STATE, HOVER_REFERENCE, 0.0, EMERGENCY_2)
    assert result.law == LawId.BIROTOR_PAPER
    assert result.controlled_axis == 1  # pitch
    assert result.rotor_speeds_rad_s[1] == 0.0 and result.rotor_speeds_rad_s[3] == 0.0
    assert result.rotor_speeds_rad_s[0] > 400.0 and result.rotor_speeds_rad_s[2] > 400.0


def test_motors_off_are_forced_to_zero_even_in_nominal():
    mode = ModeInput(FlightModeId.FAILURE_DETECTED, 3, (False, False, True, False))
    result = make().step(0.0, HOVER_STATE, HOVER_REFERENCE, 0.0, mode)
    assert result.rotor_speeds_rad_s[2] == 0.0
    assert result.controlled_axis == 2  # roll, motors 1 and 3


def test_disarmed_is_all_zero():
    result = make().step(0.0, HOVER_STATE, HOVER_REFERENCE, 0.0,
                         ModeInput(FlightModeId.DISARMED, 2, (True,) * 4))
    assert result.law == LawId.NONE
    assert not np.any(result.rotor_speeds_rad_s)


def test_laws_are_built_up_front_and_reset_at_each_switch():
    created, resets = [], []

    class Spy:
        def __init__(self, model, gains, failed_motor):
            created.append(failed_motor)
            from birotor_control.birotor_law import BirotorController
            self._law = BirotorController(model, gains, failed_motor)
            self._motor = failed_motor

        def reset(self):
            resets.append(self._motor)
            self._law.reset()

        def update(self, state, reference):
            return self._law.update(state, reference)

    supervisor = make(birotor_law_factory=Spy)
    assert created == [1, 2, 3, 4]  # nothing is built in the control loop
    supervisor.step(0.0, HOVER_STATE, HOVER_REFERENCE, 0.0, EMERGENCY_2)
    supervisor.step(0.01, HOVER_STATE, HOVER_REFERENCE, 0.0, EMERGENCY_2)
    supervisor.step(0.02, HOVER_STATE, HOVER_REFERENCE, 0.0, NOMINAL)
    supervisor.step(0.03, HOVER_STATE, HOVER_REFERENCE, 0.0, EMERGENCY_2)
    assert created == [1, 2, 3, 4]
    assert resets == [2, 2]


def test_without_state_it_holds_then_descends_blind():
    supervisor = make(hold_last_command_s=0.05, blind_descent_thrust_fraction=0.9)
    first = supervisor.step(0.0, HOVER_STATE, HOVER_REFERENCE, 0.0, EMERGENCY_2)
    held = supervisor.step(0.04, None, None, 0.0, EMERGENCY_2, InputStatus.ODOMETRY_STALE)
    assert held.holding and held.input_status == InputStatus.ODOMETRY_STALE
    np.testing.assert_array_equal(held.rotor_speeds_rad_s, first.rotor_speeds_rad_s)
    blind = supervisor.step(0.06, None, None, 0.0, EMERGENCY_2, InputStatus.ODOMETRY_STALE)
    thrust = MODEL.thrust_coefficient * np.sum(blind.rotor_speeds_rad_s ** 2)
    assert thrust == pytest.approx(0.9 * MODEL.mass_kg * MODEL.gravity_mps2)
    assert blind.rotor_speeds_rad_s[1] == 0.0 and blind.rotor_speeds_rad_s[3] == 0.0
    assert blind.rotor_speeds_rad_s[0] == blind.rotor_speeds_rad_s[2]  # no attitude torque


def test_never_a_valid_state_commands_nothing():
    result = make().step(0.0, None, None, 0.0, NOMINAL, InputStatus.ODOMETRY_INVALID)
    assert not np.any(result.rotor_speeds_rad_s)


@pytest.mark.parametrize('kwargs', [{'hold_last_command_s': -1.0},
                                    {'blind_descent_thrust_fraction': 2.0}])
def test_bad_configuration_is_refused(kwargs):
    with pytest.raises(ValueError):
        make(**kwargs)


# ---- every mode x failed motor has a defined command ----------------------------------------
def _mode_as_sent(mode: FlightModeId, failed_motor: int) -> ModeInput:
    """The ModeInput the mode manager sends for (mode, failed motor): its motors_off."""
    off = [False] * 4
    if mode == FlightModeId.DISARMED:
        off = [True] * 4
    elif failed_motor:
        off[failed_motor - 1] = True
        if mode != FlightModeId.FAILURE_DETECTED and mode != FlightModeId.NOMINAL:
            off[(failed_motor + 1) % 4] = True  # the opposite motor: pairs 1-3 and 2-4
    return ModeInput(mode, failed_motor, tuple(off))


_EXPECTED_LAW = {  # (mode, a failed motor is named) -> law
    (FlightModeId.NOMINAL, False): LawId.NOMINAL,
    (FlightModeId.NOMINAL, True): LawId.NOMINAL,
    (FlightModeId.FAILURE_DETECTED, False): LawId.NOMINAL,
    (FlightModeId.FAILURE_DETECTED, True): LawId.BIROTOR_PAPER,
    (FlightModeId.RECOVERY, False): LawId.NOMINAL,
    (FlightModeId.RECOVERY, True): LawId.BIROTOR_PAPER,
    (FlightModeId.EMERGENCY_LANDING, False): LawId.NOMINAL,
    (FlightModeId.EMERGENCY_LANDING, True): LawId.BIROTOR_PAPER,
    (FlightModeId.LANDED, False): LawId.NONE,
    (FlightModeId.LANDED, True): LawId.BIROTOR_PAPER,
    (FlightModeId.DISARMED, False): LawId.NONE,
    (FlightModeId.DISARMED, True): LawId.NONE,
}


@pytest.mark.parametrize('failed_motor', [0, 1, 2, 3, 4])
@pytest.mark.parametrize('mode', list(FlightModeId), ids=[m.name for m in FlightModeId])
def test_every_mode_and_failed_motor_has_a_defined_command(mode, failed_motor):
    """After a nominal hover, each (mode, failed motor): its law, no exception, no hold."""
    supervisor = make()
    hover = supervisor.step(0.0, HOVER_STATE, HOVER_REFERENCE, 0.0, NOMINAL)
    mode_input = _mode_as_sent(mode, failed_motor)
    result = supervisor.step(0.01, HOVER_STATE, HOVER_REFERENCE, 0.0, mode_input)
    speeds = result.rotor_speeds_rad_s
    assert result.law == _EXPECTED_LAW[(mode, bool(failed_motor))]
    assert not result.holding
    assert np.all(np.isfinite(speeds)) and np.all(speeds >= 0.0)
    assert np.all(speeds <= MODEL.max_rotor_speed_rad_s)
    assert not np.any(speeds[np.asarray(mode_input.motors_off)])  # switched-off motors: zero
    if result.law == LawId.NONE:
        assert not np.any(speeds)
    else:
        assert np.any(speeds > 100.0)  # a law flies: not the old command by default
    if mode == FlightModeId.NOMINAL and not failed_motor:
        np.testing.assert_allclose(speeds, hover.rotor_speeds_rad_s, rtol=1e-6)


def test_landed_without_a_failed_motor_switches_the_motors_off_after_a_climb():
    """The by-hand defect: a climb command, then LANDED with no failure must not hold it."""
    supervisor = make()
    climb = paper_reference_from_rep103([0.0, 0.0, 5.0], [0.0] * 3, [0.0] * 3, [0.0] * 3)
    flying = supervisor.step(0.0, HOVER_STATE, climb, 0.0, NOMINAL)
    assert np.all(flying.rotor_speeds_rad_s > 500.0)
    landed = ModeInput(FlightModeId.LANDED)
    for k in range(1, 50):
        result = supervisor.step(k * 0.01, HOVER_STATE, climb, 0.0, landed)
        assert not np.any(result.rotor_speeds_rad_s) and result.law == LawId.NONE
    without_state = supervisor.step(0.5, None, None, 0.0, landed, InputStatus.ODOMETRY_STALE)
    assert not np.any(without_state.rotor_speeds_rad_s)


def test_a_law_that_refuses_its_step_does_not_keep_the_hold_alive():
    """A law raising ValueError (the node then steps without a state): held at most the hold
    time from the last step the law did command, then the blind descent."""
    refusing = {'on': False}

    class Law:
        def __init__(self, model, gains, failed_motor):
            from birotor_control.birotor_law import BirotorController
            self._law = BirotorController(model, gains, failed_motor)

        def reset(self):
            self._law.reset()

        def update(self, state, reference):
            if refusing['on']:
                raise ValueError('refused')
            return self._law.update(state, reference)

    supervisor = make(birotor_law_factory=Law, hold_last_command_s=0.05)
    first = supervisor.step(0.0, HOVER_STATE, HOVER_REFERENCE, 0.0, EMERGENCY_2)
    refusing['on'] = True
    results = []
    for k in range(1, 11):
        with pytest.raises(ValueError):
            supervisor.step(k * 0.01, HOVER_STATE, HOVER_REFERENCE, 0.0, EMERGENCY_2)
        results.append(supervisor.step(k * 0.01, None, None, 0.0, EMERGENCY_2,
                                       InputStatus.ODOMETRY_INVALID))
    np.testing.assert_array_equal(results[3].rotor_speeds_rad_s, first.rotor_speeds_rad_s)
    thrust = MODEL.thrust_coefficient * np.sum(results[-1].rotor_speeds_rad_s ** 2)
    assert thrust == pytest.approx(0.9 * MODEL.mass_kg * MODEL.gravity_mps2)  # blind descent
