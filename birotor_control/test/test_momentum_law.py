"""
The momentum-aware emergency law (momentum_law.py): its steady spin and its interface.

Its design checks on the simulator's linearisation and its closed-loop runs through the
in-process engine are in ros_ws/src/birotor_tools/test/test_momentum_law_closed_loop.py
(numbers: birotor_control/benchmark/stability_analysis.py, compare_laws.py,
docs/birotor_stability.md).
"""

import numpy as np
import pytest

from birotor_control.birotor_law import BirotorController, ControlledAxis
from birotor_control.frames import hold_reference_paper, paper_state_from_euler
from birotor_control.momentum_law import (
    EmergencyLaw,
    GyroscopicSetting,
    LqrWeights,
    MomentumAwareController,
    make_emergency_controller,
    spin_equilibrium,
)
from birotor_control.params import BirotorGains, ModelParams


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
    for setting in GyroscopicSetting:
        eq = spin_equilibrium(ModelParams(), LqrWeights(gyroscopic_setting=setting),
                              ControlledAxis.ROLL)
        assert eq.spin_rate_rad_s == pytest.approx(-7.474, abs=1e-3)
        assert eq.total_momentum_n_m_s == pytest.approx(0.00376, abs=1e-5)


# ---------------------------------------------------------------------------- the interface
def test_factory_and_output():
    model, gains = ModelParams(), BirotorGains()
    assert isinstance(make_emergency_controller('backstepping', model, gains, 2),
                      BirotorController)
    ctrl = make_emergency_controller(EmergencyLaw.MOMENTUM_LQR, model, gains, 3)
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
