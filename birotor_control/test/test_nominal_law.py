"""nominal_law.py: the four-rotor geometric controller (Lee et al. 2010)."""

import math

import numpy as np
import pytest

from birotor_control.allocation import wrench_from_squared_speeds
from birotor_control.frames import hold_reference_paper, paper_state_from_euler
from birotor_control.nominal_law import NominalController
from birotor_control.params import ModelParams, NominalGains

MODEL = ModelParams()


def test_hover_equilibrium():
    state = paper_state_from_euler([0.0, 0.0, -1.0], np.zeros(3), [0.0, 0.0, 0.4], np.zeros(3))
    out = NominalController(MODEL, NominalGains()).update(state, hold_reference_paper(state.p),
                                                          0.4)
    w = math.sqrt(MODEL.mass_kg * MODEL.gravity_mps2 / (4 * MODEL.thrust_coefficient))
    np.testing.assert_allclose(out.rotor_speeds_rad_s, [w] * 4)
    np.testing.assert_allclose(out.torque_n_m, 0.0, atol=1e-12)
    assert out.saturated == (False,) * 4


def test_torque_signs_turn_towards_the_reference():
    # A position error along +x (paper world) needs the nose down (negative pitch torque, FRD);
    # a yaw reference to the left of the heading (psi_d > psi) a positive yaw torque.
    level = paper_state_from_euler(np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))
    ctrl = NominalController(MODEL, NominalGains())
    out = ctrl.update(level, hold_reference_paper([0.5, 0.0, 0.0]), 0.0)
    assert out.torque_n_m[1] < 0.0
    ctrl.reset()
    out = ctrl.update(level, hold_reference_paper(np.zeros(3)), 0.3)
    assert out.torque_n_m[2] > 0.0
    wrench = wrench_from_squared_speeds(MODEL, np.asarray(out.rotor_speeds_rad_s) ** 2)
    np.testing.assert_allclose(wrench[1:], out.torque_n_m, atol=1e-9)


def test_non_finite_input_raises():
    state = paper_state_from_euler(np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError):
        NominalController(MODEL, NominalGains()).update(state, hold_reference_paper(np.zeros(3)),
                                                        math.nan)
