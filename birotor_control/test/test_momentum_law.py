"""
The momentum-aware emergency law (momentum_law.py): its steady spin and its interface.

Its design checks on the simulator's linearisation and its closed-loop runs through the
in-process engine are in ros_ws/src/birotor_tools/test/test_momentum_law_closed_loop.py
(numbers: ros_ws/tools/stability_analysis.py, compare_laws.py,
docs/birotor_stability.md).
"""

import math

import numpy as np
import pytest

from birotor_control.birotor_law import BirotorController, ControlledAxis
from birotor_control.controller_parameters import make_emergency_controller
from birotor_control.frames import hold_reference_paper, paper_state_from_euler
from birotor_control.momentum_law import (
    LqrWeights,
    MomentumAwareController,
    design_attitude_lqr,
    spin_equilibrium,
    tilt_error,
)
from birotor_control.params import BirotorGains, EmergencyLaw, ModelParams
from birotor_node_kit.shared_parameters import GyroscopicModel


# ----------------------------------------------------------------------------- the design
def test_steady_spin_momenta_consistent_pitch():
    eq = spin_equilibrium(ModelParams(), LqrWeights(), ControlledAxis.PITCH)
    assert eq.spin_rate_rad_s == pytest.approx(7.474, abs=1e-3)  # tau_psi / F_o,z, FRD
    assert eq.body_momentum_n_m_s == pytest.approx(0.03513, abs=1e-5)
    assert eq.rotor_momentum_n_m_s == pytest.approx(-0.03889, abs=1e-5)  # against the spin
    assert eq.total_momentum_n_m_s == pytest.approx(-0.00376, abs=1e-5)
    paper = spin_equilibrium(ModelParams(), LqrWeights(gyroscopic_setting='paper'),
                             ControlledAxis.PITCH)
    assert paper.total_momentum_n_m_s == pytest.approx(0.07401, abs=1e-5)


def test_roll_pair_spins_the_other_way_with_the_same_cancellation():
    for setting in GyroscopicModel:
        eq = spin_equilibrium(ModelParams(), LqrWeights(gyroscopic_setting=setting),
                              ControlledAxis.ROLL)
        assert eq.spin_rate_rad_s == pytest.approx(-7.474, abs=1e-3)
        assert eq.total_momentum_n_m_s == pytest.approx(0.00376, abs=1e-5)


# ---------------------------------------------------------------------------- the interface
def test_factory_and_output():
    model, gains = ModelParams(), BirotorGains()
    assert isinstance(make_emergency_controller('paper', model, gains, 2),
                      BirotorController)
    ctrl = make_emergency_controller(EmergencyLaw.MOMENTUM, model, gains, 3)
    assert isinstance(ctrl, MomentumAwareController)
    assert ctrl.controlled_axis is ControlledAxis.ROLL and ctrl.motors_off == (1, 3)
    with pytest.raises(ValueError):
        make_emergency_controller('pid', model, gains, 2)
    with pytest.raises(ValueError):
        LqrWeights(gyroscopic_setting='other')
    state = paper_state_from_euler(np.zeros(3), np.zeros(3), (0.02, -0.01, 0.3),
                                   (0.0, 0.0, -7.47))
    out = ctrl.update(state, hold_reference_paper(np.zeros(3)))
    assert out.rotor_speeds_rad_s[0] == 0.0 and out.rotor_speeds_rad_s[2] == 0.0
    assert out.thrust_n == pytest.approx(model.mass_kg * model.gravity_mps2, rel=1e-3)
    assert out.lyapunov_derivative < 0.0 and out.alpha_mps2 == 0.0
    ctrl.reset()


def test_tilt_error_is_the_angle_and_keeps_growing_past_90_deg():
    small = np.array([0.01, -0.02, math.sqrt(1 - 0.01**2 - 0.02**2)])
    assert tilt_error(small) == pytest.approx((0.01, -0.02), rel=1e-3)
    a = math.radians(120.0)
    ex, ey = tilt_error(np.array([math.sin(a), 0.0, math.cos(a)]))
    assert ex == pytest.approx(a) and ey == 0.0  # the sine would be 0.87 and falling
    assert tilt_error(np.array([0.0, 0.0, -1.0])) == (pytest.approx(math.pi), 0.0)


def test_motor_lag_adds_the_applied_torque_to_the_design_and_to_the_law():
    model, gains = ModelParams(), BirotorGains()
    lagged = design_attitude_lqr(model, LqrWeights(motor_time_constant_s=0.03),
                                 ControlledAxis.PITCH, 0.01)
    assert lagged.K.shape == (1, 5) and lagged.A.shape == (5, 5)
    assert np.all(np.abs(lagged.closed_loop_eigenvalues()) < 1.0)
    assert design_attitude_lqr(model, LqrWeights(), ControlledAxis.PITCH, 0.01).K.shape == (1, 4)
    law = make_emergency_controller('momentum', model, gains, 2,
                                    LqrWeights(motor_time_constant_s=0.03))
    state = paper_state_from_euler(np.zeros(3), np.zeros(3), (0.0, 0.2, 0.0),
                                   (0.0, 0.0, -7.47))
    first = law.update(state, hold_reference_paper(np.zeros(3))).tau_controlled_n_m
    second = law.update(state, hold_reference_paper(np.zeros(3))).tau_controlled_n_m
    assert first != second  # the estimate of the applied torque moved
    law.reset()
    assert law.update(state, hold_reference_paper(np.zeros(3))).tau_controlled_n_m == first
    with pytest.raises(ValueError, match='motor_time_constant_s'):
        LqrWeights(motor_time_constant_s=-0.01)


def test_the_law_flies_past_the_euler_configuration_space():
    """Tilted 100 deg the law still answers (reduced attitude: no Euler-angle limit)."""
    law = make_emergency_controller('momentum', ModelParams(), BirotorGains(), 2)
    state = paper_state_from_euler(np.zeros(3), np.zeros(3), (math.radians(100.0), 0.0, 0.0),
                                   (0.0, 0.0, -7.47))
    out = law.update(state, hold_reference_paper(np.zeros(3)))
    assert np.all(np.isfinite(out.rotor_speeds_rad_s))
