"""allocation.py: (3), (4) and the roll analogue, inverted and clamped."""

import numpy as np
import pytest

from birotor_control.allocation import (
    PITCH_PAIR,
    ROLL_PAIR,
    allocation_matrix,
    birotor_squared_speeds,
    clamp_squared_speeds,
    desaturated_quadrotor_squared_speeds,
    quadrotor_squared_speeds,
    wrench_from_squared_speeds,
)
from birotor_control.params import ModelParams

MODEL = ModelParams()
RNG = np.random.default_rng(3)


def test_matrix_is_the_simulators_mixer_in_frd():
    # The simulator builds its mixer from the motor geometry of docs/conventions.md (FLU);
    # in FRD tau_phi = tau_x, tau_theta = -tau_y, tau_psi = -tau_z must give the paper's (3).
    dynamics = pytest.importorskip('birotor_sim.dynamics')
    vehicle = pytest.importorskip('birotor_sim.vehicle')
    mix_flu = dynamics.mixer_matrix(vehicle.VehicleParams())
    np.testing.assert_allclose(np.diag([1, 1, -1, -1]) @ mix_flu, allocation_matrix(MODEL),
                               rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize('trial', range(10))
def test_quadrotor_inverse(trial):
    w_sq = RNG.uniform(1e5, 3e5, size=4)
    wrench = wrench_from_squared_speeds(MODEL, w_sq)
    np.testing.assert_allclose(quadrotor_squared_speeds(MODEL, wrench[0], wrench[1:]), w_sq,
                               rtol=1e-10)


@pytest.mark.parametrize('pair,row,yaw_sign', [(PITCH_PAIR, 2, 1.0), (ROLL_PAIR, 1, -1.0)])
def test_birotor_pairs(pair, row, yaw_sign):
    u, tau = 11.0, 0.1
    w_sq = birotor_squared_speeds(MODEL, pair, u, tau)
    off = [m for m in (1, 2, 3, 4) if m not in pair]
    assert all(w_sq[m - 1] == 0.0 for m in off)
    wrench = wrench_from_squared_speeds(MODEL, w_sq)
    assert wrench[0] == pytest.approx(u)
    assert wrench[row] == pytest.approx(tau)
    other = 3 - row  # the off axis (1 <-> 2)
    assert wrench[other] == pytest.approx(0.0, abs=1e-15)
    # (5): tau_psi = c u / rho (pitch pair), -c u / rho (roll pair, spins the other way).
    c, rho = MODEL.drag_torque_coefficient, MODEL.thrust_coefficient
    assert wrench[3] == pytest.approx(yaw_sign * c * u / rho)


def test_clamp_flags_and_off_motors():
    w_max_sq = MODEL.max_rotor_speed_sq
    speeds, sat = clamp_squared_speeds(MODEL, [-5.0, 4.0, 2 * w_max_sq, 100.0], off_motors=(2,))
    np.testing.assert_allclose(speeds, [0.0, 0.0, MODEL.max_rotor_speed_rad_s, 10.0])
    assert sat == (True, False, True, False)


def test_desaturation_matches_the_inverse_when_nothing_saturates():
    model = ModelParams()
    torque = (0.05, -0.03, 0.01)
    np.testing.assert_allclose(desaturated_quadrotor_squared_speeds(model, 12.0, torque),
                               quadrotor_squared_speeds(model, 12.0, torque), rtol=1e-12)


def test_desaturation_gives_up_yaw_first_and_keeps_roll_pitch():
    model = ModelParams()
    w2max = model.max_rotor_speed_sq
    # hover thrust, a large roll torque and a yaw torque the rotors cannot add on top
    thrust, torque = 11.77, (1.0, 0.0, 0.2)
    raw = quadrotor_squared_speeds(model, thrust, torque)
    assert raw.min() < 0.0 or raw.max() > w2max
    w2 = desaturated_quadrotor_squared_speeds(model, thrust, torque)
    assert w2.min() >= -1e-9 and w2.max() <= w2max * (1 + 1e-12)
    u, tau_phi, tau_theta, tau_psi = wrench_from_squared_speeds(model, w2)
    assert tau_phi == pytest.approx(1.0) and tau_theta == pytest.approx(0.0, abs=1e-9)
    assert 0.0 <= tau_psi < 0.2  # yaw reduced, same sign
    # roll/pitch beyond the range alone: scaled down, every rotor in range
    w2 = desaturated_quadrotor_squared_speeds(model, thrust, (5.0, 5.0, 0.0))
    assert w2.min() >= -1e-9 and w2.max() <= w2max * (1 + 1e-12)
