"""
The momentum-aware emergency law (momentum_law.py) on the simulator: linearised and in closed
loop through the in-process engine (the flight software's own cores).

Pinned here (numbers: ros_ws/tools/stability_analysis.py, compare_laws.py,
docs/birotor_stability.md):
* on the 'consistent' setting the LQR lands cases A and C within 2 cm and case B (noise,
  4 deg initial roll and pitch) within 10 cm, for any failed motor;
* its sampled-data closed loop linearised about the steady spin on the simulator is stable
  (all 11 eigenvalues inside the unit circle), and it is NOT when designed for the other sign
  of the rotor momentum: the sign must be known;
* the paper's law on the 'consistent' setting diverges (the zero dynamics of its pitch output
  are unstable there: roll grows at ~8 rad/s);
* on the 'paper' setting the LQR (designed for it) tracks case A at least as well as the
  paper's law.

paper_cases.paper_case(law='momentum') flies the LQR designed for the setting flown (or for
lqr_design), as the controller node builds it from the scenario.
"""

import math

import numpy as np
import pytest

from birotor_control.birotor_law import ControlledAxis
from birotor_control.momentum_law import design_attitude_lqr
from birotor_sim.vehicle import VehicleParams
from birotor_tools import stability_analysis as sa
from birotor_tools.paper_cases import fly, paper_case


# ----------------------------------------------------------------------------- the design
@pytest.mark.parametrize('setting', ['consistent', 'paper'])
def test_design_model_matches_the_simulator_linearisation(setting):
    vehicle = VehicleParams()
    plant = sa.Plant(vehicle, setting, 2)
    w_bar = vehicle.hover_rotor_speed_rad_s(2)
    speeds = np.array([w_bar, 0.0, w_bar, 0.0])
    r_bar = sa.hover_spin_rate_frd(vehicle, 2)

    def wdot(w):
        return plant.omega_dot_frd(sa._attitude_x(plant, np.array([0.0, 0.0, *w])), speeds)

    J = sa.jacobian(wdot, np.array([0.0, 0.0, r_bar]))
    design = design_attitude_lqr(sa.model_from_vehicle(vehicle),
                                 sa.lqr_weights_for(setting, vehicle), ControlledAxis.PITCH,
                                 0.01)
    np.testing.assert_allclose(J[:2, :2], design.A[:2, :2], atol=1e-6)
    assert np.all(np.abs(design.closed_loop_eigenvalues()) < 1.0)


@pytest.mark.parametrize('setting, failed_motor', [('consistent', 2), ('consistent', 1),
                                                   ('paper', 2)])
def test_linearised_sampled_data_closed_loop_is_stable(setting, failed_motor):
    vehicle = VehicleParams()
    step = sa.lqr_full_map(vehicle, setting, setting, failed_motor)
    eig = sa.discrete_eigenvalues(step, sa.lqr_equilibrium(vehicle, failed_motor, full=True))
    assert eig.size == 11
    assert np.max(np.abs(eig)) < 0.995


@pytest.mark.parametrize('flown, designed', [('paper', 'consistent'), ('consistent', 'paper')])
def test_design_for_the_wrong_momentum_sign_is_unstable(flown, designed):
    vehicle = VehicleParams()
    step = sa.lqr_full_map(vehicle, flown, designed, 2)
    eig = sa.discrete_eigenvalues(step, sa.lqr_equilibrium(vehicle, 2, full=True))
    assert np.max(np.abs(eig)) > 1.02  # 1.04 and 1.12 with the large-error weights


def test_paper_angle_loop_eigenvalues_per_setting():
    vehicle = VehicleParams()
    assert sa.check_paper_angle_loop(vehicle, 2) < 1e-9
    _, disc_paper = sa.paper_loop_eigenvalues(vehicle, 'paper')
    _, disc_cons = sa.paper_loop_eigenvalues(vehicle, 'consistent')
    assert np.max(np.abs(disc_paper)) < 1.0
    # a real eigenvalue near exp(8 T): the unstable zero dynamics of the pitch output
    assert np.max(np.abs(disc_cons)) > 1.07


# ------------------------------------------------------------------------- closed loops
@pytest.mark.parametrize('case', ['A', 'C'])
def test_lqr_lands_cases_a_and_c_on_the_consistent_model(case):
    m = fly(paper_case(case, 'consistent', law='momentum')).metrics()
    assert not m.diverged
    assert m.max_error_trajectory_m < 0.02
    assert m.max_error_hold_m < 0.02
    assert m.final_error_m < 0.005
    assert m.saturation_fraction == 0.0


def test_lqr_case_b_with_noise_on_the_consistent_model():
    m = fly(paper_case('B', 'consistent', seed=1, law='momentum')).metrics()
    assert not m.diverged
    assert m.final_error_m < 0.10
    assert m.max_error_trajectory_m < 0.15


@pytest.mark.parametrize('failed_motor', [1, 4])
def test_lqr_any_failed_motor(failed_motor):
    result = fly(paper_case('A', 'consistent', failed_motor=failed_motor, law='momentum'))
    m = result.metrics()
    assert not m.diverged and m.max_error_trajectory_m < 0.02
    sign = 1.0 if failed_motor in (1, 3) else -1.0  # 1, 3 off spins about +z_FLU
    assert sign * np.mean(result.body_rates_flu_rad_s[-100:, 2]) == pytest.approx(7.47, abs=0.1)


def test_paper_law_diverges_on_the_consistent_model():
    """The paper's law, as it is: roll leaves 30 deg within 2 s and the law gives up."""
    result = fly(paper_case('A', 'consistent'))
    m = result.metrics()
    roll = np.abs(result.rpy_rad[:, 0])
    first = int(np.argmax(roll > math.radians(30.0)))
    assert roll[first] > math.radians(30.0)
    assert result.time_s[first] < 2.0
    assert m.diverged and m.divergence_time_s < 2.5


def test_lqr_at_least_as_good_as_the_paper_law_on_the_paper_model():
    paper_law = fly(paper_case('A', 'paper')).metrics()
    lqr = fly(paper_case('A', 'paper', law='momentum')).metrics()
    assert not paper_law.diverged and not lqr.diverged
    assert lqr.max_error_trajectory_m <= paper_law.max_error_trajectory_m
