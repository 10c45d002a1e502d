"""The simulator's control-period stepping (stepping.py), without ROS."""

import numpy as np
import pytest

from birotor_sim.simulator import InitialState, NoiseConfig, SimConfig, Simulator
from birotor_sim.stepping import ControlPeriodStepper
from birotor_sim.vehicle import VehicleParams

HOVER = VehicleParams().hover_rotor_speed_rad_s(4)


def _stepper(delay: int = 0, end_s: float = 0.0, noise: bool = False) -> ControlPeriodStepper:
    config = SimConfig(ground_enabled=False, seed=3,
                       noise=NoiseConfig.paper_case_b() if noise else NoiseConfig())
    initial = InitialState(position_m=(0.0, 0.0, 1.0), rotor_speeds_rad_s=(HOVER,) * 4)
    return ControlPeriodStepper(Simulator(VehicleParams(), config, initial), 0.01, end_s,
                                delay)


def test_states_are_stamped_per_period_and_the_end_time_holds():
    stepper = _stepper(end_s=0.03)
    outputs = [stepper.start()] + [stepper.advance() for _ in range(3)]
    assert [o.time_ns for o in outputs] == [0, 10_000_000, 20_000_000, 30_000_000]
    assert [o.finished for o in outputs] == [False, False, False, True]
    assert outputs[-1].truth.time_s == pytest.approx(0.03)


def test_each_state_is_measured_once_with_the_seeded_noise():
    # the node and the engine draw the same noise: one measurement per published state
    a, b = _stepper(noise=True), _stepper(noise=True)
    first = [a.start()] + [a.advance() for _ in range(2)]
    second = [b.start()] + [b.advance() for _ in range(2)]
    for x, y in zip(first, second, strict=True):
        np.testing.assert_array_equal(x.measured.position_m, y.measured.position_m)
    assert not np.array_equal(first[1].measured.position_m, first[1].truth.position_m)


def test_a_command_delay_applies_each_command_that_many_periods_later():
    stepper = _stepper(delay=2)
    stepper.start()
    commands = [(HOVER + 10.0 * k,) * 4 for k in range(1, 4)]
    applied = []
    for command in commands:
        stepper.set_command(command)
        applied.append(stepper.simulator.rotor_command.tolist())
        stepper.advance()
    assert applied == [[HOVER] * 4, [HOVER] * 4, list(commands[0])]


def test_a_late_fault_acts_from_now():
    stepper = _stepper()
    stepper.start()
    stepper.advance()
    fault = stepper.add_fault(2, 0.0, 0.0)
    assert fault.onset_time_s == pytest.approx(0.01)
    with pytest.raises(ValueError):
        _stepper(delay=-1)
