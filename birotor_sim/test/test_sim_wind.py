"""Wind and translational air friction in the simulator core (no ROS)."""

import math

import numpy as np
import pytest

from birotor_node_kit.jit import JIT_ENABLED
from birotor_sim import dynamics
from birotor_sim.simulator import InitialState, SimConfig, Simulator
from birotor_sim.vehicle import VehicleParams
from birotor_sim.wind import MAX_FREQUENCY_HZ, gust_table

V = VehicleParams()
HOVER = V.hover_rotor_speed_rad_s(4)


def _hovering(config: SimConfig) -> Simulator:
    """Level, at hover speed, ground off: only the air friction acts horizontally."""
    sim = Simulator(V, config, InitialState(position_m=(0.0, 0.0, 5.0),
                                            rotor_speeds_rad_s=(HOVER,) * 4))
    sim.set_rotor_command([HOVER] * 4)
    return sim


def test_steady_wind_drags_a_level_hover_as_first_order_lag():
    """m v' = -D (v - w): v(t) = w (1 - exp(-D t / m)) per axis (level, yaw 0)."""
    drag, w = (0.4, 0.25, 0.0), (2.0, -1.0, 0.0)
    sim = _hovering(SimConfig(ground_enabled=False, air_drag_coefficients_n_s_m=drag,
                              wind_velocity_mps=w))
    sim.advance(2.0)
    v = sim.truth().velocity_mps
    expected = [wi * (1.0 - math.exp(-di * 2.0 / V.mass_kg))
                for wi, di in zip(w, drag, strict=True)]
    np.testing.assert_allclose(v, expected, atol=1e-9)
    assert abs(sim.truth().position_m[2] - 5.0) < 1e-9


def test_wind_without_air_friction_exerts_no_force():
    calm = _hovering(SimConfig(ground_enabled=False))
    windy = _hovering(SimConfig(ground_enabled=False, wind_velocity_mps=(3.0, 0.0, 0.0),
                                wind_gust_std_mps=(1.0, 1.0, 0.5)))
    calm.advance(1.0)
    windy.advance(1.0)
    np.testing.assert_array_equal(calm.truth().velocity_mps, windy.truth().velocity_mps)


def test_drag_on_still_air_slows_a_moving_vehicle():
    sim = Simulator(V, SimConfig(ground_enabled=False, air_drag_coefficients_n_s_m=(0.5,) * 3),
                    InitialState(position_m=(0.0, 0.0, 5.0), velocity_mps=(2.0, 0.0, 0.0),
                                 rotor_speeds_rad_s=(HOVER,) * 4))
    sim.set_rotor_command([HOVER] * 4)
    sim.advance(1.0)
    assert sim.truth().velocity_mps[0] == pytest.approx(2.0 * math.exp(-0.5 / V.mass_kg),
                                                        abs=1e-9)


def test_gusts_have_the_requested_rms_band_and_seed():
    std = (1.0, 0.5, 0.0)
    table = gust_table(std, 2.0, seed=3)
    assert table.shape[1] == dynamics.N_GUST_COLUMNS
    assert set(table[:, 0].astype(int)) == {0, 1}   # no rows for the calm axis
    assert np.all(table[:, 2] <= 2 * math.pi * MAX_FREQUENCY_HZ + 1e-9)
    sim = Simulator(V, SimConfig(wind_gust_std_mps=std, wind_gust_time_constant_s=2.0, seed=3,
                                 wind_velocity_mps=(1.0, 0.0, 0.0)))
    t = np.arange(0.0, 2000.0, 0.05)
    samples = np.array([sim.wind_velocity_mps(ti) for ti in t])
    rms = np.sqrt(np.mean((samples - [1.0, 0.0, 0.0]) ** 2, axis=0))
    # the RMS over a long window is the requested std (up to the 16-sinusoid draw)
    np.testing.assert_allclose(rms[:2], std[:2], rtol=0.1)
    assert rms[2] == 0.0
    np.testing.assert_array_equal(table, gust_table(std, 2.0, seed=3))
    assert not np.array_equal(table, gust_table(std, 2.0, seed=4))


def test_gusts_move_a_draggy_vehicle_and_repeat_per_seed():
    def final(seed):
        sim = _hovering(SimConfig(ground_enabled=False, air_drag_coefficients_n_s_m=(0.4,) * 3,
                                  wind_gust_std_mps=(1.0, 1.0, 0.0), seed=seed))
        for _ in range(100):
            sim.advance(0.01)
        return sim.truth().position_m
    a, b, c = final(1), final(1), final(2)
    np.testing.assert_array_equal(a, b)
    assert np.linalg.norm(a[:2]) > 1e-3 and not np.allclose(a, c)


def test_advance_granularity_does_not_change_gusty_flight():
    """The gusts are a function of time: one 1 s call equals 100 calls of 10 ms."""
    config = SimConfig(ground_enabled=False, air_drag_coefficients_n_s_m=(0.4,) * 3,
                       wind_gust_std_mps=(1.0, 1.0, 0.3), seed=5)
    one, many = _hovering(config), _hovering(config)
    one.advance(1.0)
    for _ in range(100):
        many.advance(0.01)
    np.testing.assert_allclose(one.truth().position_m, many.truth().position_m, atol=1e-12)


@pytest.mark.skipif(not JIT_ENABLED, reason='numba JIT disabled or not installed')
def test_compiled_and_plain_python_agree_with_wind():
    prm, mix, hcoef = dynamics.pack_parameters(V, 'consistent', 0.02, 5000.0, True, 0.0,
                                               (0.3, 0.3, 0.1), (2.0, -1.0, 0.2))
    gust = gust_table((1.0, 0.7, 0.2), 1.5, seed=9)
    x0 = np.zeros(dynamics.STATE_SIZE)
    x0[0:3] = (0.0, 0.0, 2.0)
    x0[6] = 1.0
    x0[10:13] = (0.3, -0.2, 1.0)
    x0[13:17] = (400.0, 420.0, 410.0, 390.0)
    cmd = np.array([380.0, 400.0, 390.0, 370.0])
    results = []
    for func in (dynamics.integrate, dynamics.integrate.py_func):
        x, td = x0.copy(), np.zeros(dynamics.N_TOUCHDOWN)
        steps = func(x, 1500, 0.001, cmd, np.ones(4), prm, mix, hcoef, td, 0.25, gust)
        results.append((steps, x))
    assert results[0][0] == results[1][0]
    np.testing.assert_allclose(results[0][1], results[1][1], rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize('field, value', [('air_drag_coefficients_n_s_m', (-0.1, 0.0, 0.0)),
                                          ('wind_velocity_mps', (math.nan, 0.0, 0.0)),
                                          ('wind_gust_std_mps', (0.0, -1.0, 0.0)),
                                          ('wind_gust_time_constant_s', 0.0)])
def test_bad_wind_settings_are_refused_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        SimConfig(**{field: value})
