"""
Closed loop through the in-process engine (the flight software's own cores, no ROS): the
paper's cases, the roll variant, a failure from four-rotor hover, the nominal hover.

Findings pinned here (see also ros_ws/tools/cases_table.py):
* On the 'consistent' gyroscopic setting (rotor momentum opposite to the body's spin, as
  physics has it) the paper's law diverges: the uncontrolled roll grows monotonically
  (no oscillation) until the law leaves its configuration space, at ~1.4 s in case A.
* For a failure of motor 1 or 3 (roll variant) birotor_sim's 'paper' setting is physically the
  'consistent' one (its g_a takes every rotor as spinning about +z_FRD, and that birotor spins
  about -z_FRD), so the paper's law diverges there the same way. The roll variant is shown to
  land on the design model with the paper's g_a mirrored (rotor momentum along that spin).
"""

import math

from design_model import run_design_model
import numpy as np
import pytest

from birotor_planner import cases
from birotor_sim.vehicle import VehicleParams
from birotor_tools.paper_cases import fly, hover_failure, nominal_hover, paper_case


def test_case_a_reaches_the_origin_without_saturation():
    result = fly(paper_case('A', 'paper'))
    m = result.metrics()
    assert not m.diverged
    assert m.max_error_trajectory_m < 0.02 and m.max_error_hold_m < 0.02
    assert m.final_error_m < 0.005
    assert m.saturation_fraction == 0.0
    assert m.max_uncontrolled_angle_rad < math.radians(1.0)
    # Fig. 4(c): the spin settles near 7 rad/s about z_FRD (-z_FLU).
    assert np.mean(result.body_rates_flu_rad_s[-100:, 2]) == pytest.approx(-7.47, abs=0.1)
    assert np.all(result.lyapunov_derivative <= 0.0)


def test_case_b_with_noise_and_case_c_stay_bounded():
    b = fly(paper_case('B', 'paper', seed=1)).metrics()
    assert not b.diverged and b.max_error_trajectory_m < 0.2 and b.final_error_m < 0.1
    assert b.max_uncontrolled_angle_rad < math.radians(10.0)
    c = fly(paper_case('C', 'paper')).metrics()
    assert not c.diverged and c.max_error_trajectory_m < 0.02 and c.saturation_fraction == 0.0


def test_consistent_setting_diverges_by_a_monotonic_roll_growth():
    result = fly(paper_case('A', 'consistent'))
    m = result.metrics()
    assert m.diverged and 1.0 < m.divergence_time_s < 2.0
    roll = np.abs(result.rpy_rad[:, 0])
    window = (roll > math.radians(0.01)) & (roll < math.radians(20.0))
    t = result.time_s[window]
    assert np.all(np.diff(roll[window]) > 0.0)  # grows without oscillating
    rate = np.polyfit(t, np.log(roll[window]), 1)[0]
    assert 6.0 < rate < 14.0  # e-folding in ~0.1 s


def test_design_model_reproduces_the_simulator_on_case_a():
    # The test's own rigid-body model with the paper's g_a gives case A as birotor_sim does.
    ours = run_design_model(2, +1.0, cases.case_a_trajectory(), 30.0, (1.0, -1.0, -1.0), 3.0)
    theirs = fly(paper_case('A', 'paper'))
    assert ours['error_m'].max() == pytest.approx(theirs.error_m.max(), rel=1e-3)


def test_motor_1_failure_lands_with_the_roll_variant_on_the_mirrored_model():
    # 1 and 3 off, roll controlled, spin about -z_FRD, rotor momentum along the spin (the
    # mirror image of the paper's case A): the same accuracy as case A.
    result = run_design_model(1, -1.0, cases.case_a_trajectory(), 30.0, (1.0, -1.0, -1.0),
                              -3.0)
    assert result['error_m'].max() < 0.02
    assert result['error_m'][-1] < 0.005
    assert not np.any(result['saturated'])
    assert result['uncontrolled_rad'].max() < math.radians(1.0)


@pytest.mark.xfail(strict=True, reason='birotor_sim has no setting in which the rotor momentum '
                   'of the 2-4 pair turns with that birotor: its paper g_a is the consistent '
                   'case there, where the paper law diverges (module docstring)')
def test_motor_1_failure_lands_with_the_roll_variant_on_birotor_sim():
    m = fly(paper_case('A', 'paper', failed_motor=1)).metrics()
    assert not m.diverged and m.max_error_trajectory_m < 0.02


@pytest.mark.parametrize('failed_motor', [2, 4])
def test_failure_from_four_rotor_hover_lands(failed_motor):
    hover = (0.5, -0.5, 1.5)
    result = fly(hover_failure(failed_motor, hover, fault_onset_s=2.0, duration_s=20.0))
    m = result.metrics()
    assert not m.diverged
    assert result.switch_time_s == pytest.approx(2.01)  # one control period after the loss
    td = result.touchdown
    assert td is not None and td['t'] < result.trajectory_end_s + 2.0
    assert m.final_error_m < 0.05  # horizontal distance to the landing point
    assert td['vertical_speed'] < 0.2 and td['tilt'] < math.radians(5.0)
    assert m.saturation_fraction == 0.0
    assert m.max_error_trajectory_m < 0.3


def test_nominal_hover():
    # From an offset, tilted, turning start the nominal law settles on the hover point and the
    # yaw reference; the last 3 s stay within 1 cm.
    result = fly(nominal_hover((0.0, 0.0, 1.0), (0.3, -0.2, 1.2), 10.0, roll_rad=0.1,
                               pitch_rad=-0.05, yaw_rad=0.5,
                               angular_velocity_rad_s=(0.2, 0.0, 0.3), yaw_reference_rad=0.2))
    assert not result.diverged
    last = result.time_s > 7.0
    assert result.error_m[last].max() < 0.01
    assert abs(result.rpy_rad[-1, 2] - 0.2) < math.radians(1.0)
    assert not result.saturated[result.time_s > 2.0].any()


def test_latency_is_applied():
    # One control period of command delay (physics.command_delay_periods) still lands case A
    # within 2 cm; the delayed first period flies the initial birotor hover speeds.
    from birotor_tools.engine import node_values
    case = paper_case('A', 'paper', latency_steps=1)
    w = VehicleParams().hover_rotor_speed_rad_s(2)
    assert node_values(case)['simulator']['initial.rotor_speeds_rad_s'] == [w, 0.0, w, 0.0]
    delayed = fly(case)
    m = delayed.metrics()
    assert not m.diverged and m.max_error_trajectory_m < 0.05
    on_time = fly(paper_case('A', 'paper'))
    assert not np.array_equal(delayed.error_m, on_time.error_m)  # the delay is applied
