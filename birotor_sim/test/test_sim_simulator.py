"""Simulator: hover, birotor spin, free fall, rotors, faults, ground contact, the API contract."""

import math

import numpy as np
import pytest

from birotor_node_kit.shared_parameters import GyroscopicModel
from birotor_sim.rotations import quat_to_rotation_matrix
from birotor_sim.simulator import (
    InitialState,
    MotorFault,
    NoiseConfig,
    SimConfig,
    Simulator,
    State,
    Touchdown,
)
from birotor_sim.vehicle import VehicleParams

V = VehicleParams()
G = V.gravity_mps2
W4 = V.hover_rotor_speed_rad_s(4)
W2 = V.hover_rotor_speed_rad_s(2)
FLYING = SimConfig(ground_enabled=False)


def snapshot(sim: Simulator) -> tuple:
    t = sim.truth()
    return (t.time_s, t.position_m.tobytes(), t.velocity_mps.tobytes(),
            t.orientation_wxyz.tobytes(), t.angular_velocity_rad_s.tobytes(),
            t.rotor_speeds_rad_s.tobytes(), t.on_ground, sim.rotor_command.tobytes(),
            sim.command_saturated.tobytes())


# ------------------------------------------------------------------------------ flight
@pytest.mark.parametrize('model', list(GyroscopicModel))
def test_quadrotor_hover_holds_position(model):
    sim = Simulator(V, SimConfig(gyroscopic_model=model),
                    InitialState(position_m=(1.0, -2.0, 3.0), yaw_rad=0.7,
                                 rotor_speeds_rad_s=(W4,) * 4))
    sim.advance(5.0)
    t = sim.truth()
    assert t.time_s == pytest.approx(5.0, abs=1e-12)
    assert np.max(np.abs(t.position_m - (1.0, -2.0, 3.0))) < 1e-6
    assert np.max(np.abs(t.angular_velocity_rad_s)) < 1e-9
    assert t.euler_rpy_rad()[2] == pytest.approx(0.7, abs=1e-9)
    assert not t.on_ground


@pytest.mark.parametrize('model', list(GyroscopicModel))
def test_birotor_hover_spins_up_to_tau_psi_over_friction(model):
    """Motors 2, 4 off: (4d) spins the body at -tau_psi / F_o,z about z_FLU, ~ -7.47 rad/s."""
    sim = Simulator(V, SimConfig(gyroscopic_model=model),
                    InitialState(rotor_speeds_rad_s=(W2, 0.0, W2, 0.0)))
    sim.add_fault(MotorFault(2, 0.0, 0.0))
    sim.add_fault(MotorFault(4, 0.0, 0.0))
    sim.advance(2.0)  # 30 time constants I_z / F_o,z = 67 ms
    t = sim.truth()
    tau_psi = V.drag_torque_coefficient * 2.0 * W2 ** 2  # (4d) = c m g / rho (5)
    expected = -tau_psi / V.friction_coefficients[2]
    assert expected == pytest.approx(-7.474, abs=1e-3)
    assert t.angular_velocity_rad_s[2] == pytest.approx(expected, rel=1e-9)
    assert np.max(np.abs(t.angular_velocity_rad_s[:2])) < 1e-9
    assert np.max(np.abs(t.position_m - (0.0, 0.0, 1.0))) < 1e-6
    np.testing.assert_allclose(t.rotor_speeds_rad_s, (W2, 0.0, W2, 0.0))


def test_free_fall_is_exact():
    initial = InitialState(position_m=(0.0, 0.0, 10.0), velocity_mps=(1.0, 0.0, 2.0),
                           roll_rad=0.3, pitch_rad=0.2)
    sim = Simulator(V, FLYING, initial)
    sim.advance(1.5)
    t = sim.truth()
    np.testing.assert_allclose(t.position_m, (1.5, 0.0, 10.0 + 2.0 * 1.5 - 0.5 * G * 1.5 ** 2),
                               atol=1e-10)
    np.testing.assert_allclose(t.velocity_mps, (1.0, 0.0, 2.0 - G * 1.5), atol=1e-10)
    np.testing.assert_allclose(t.euler_rpy_rad(), (0.3, 0.2, 0.0), atol=1e-12)


def test_thrust_acts_along_body_z():
    """Rolled by phi with T = m g: a = g (R e3 - e3) = g (0, -sin phi, cos phi - 1)."""
    phi = 0.3
    sim = Simulator(V, FLYING, InitialState(roll_rad=phi, rotor_speeds_rad_s=(W4,) * 4))
    sim.advance(0.1)
    t = sim.truth()
    # R e3 = (0, -sin phi, cos phi): a roll about +x_FLU tips the thrust towards -y
    np.testing.assert_allclose(t.velocity_mps, 0.1 * G * np.array(
        [0.0, -math.sin(phi), math.cos(phi) - 1.0]), atol=1e-9)


# ------------------------------------------------------------------------------ rotors
def test_command_clamp_and_saturation_flags():
    sim = Simulator(V, FLYING)
    sim.set_rotor_command((700.0, 630.0, 100.0, 0.0))
    np.testing.assert_array_equal(sim.command_saturated, [True, False, False, False])
    sim.advance(0.001)
    np.testing.assert_array_equal(sim.truth().rotor_speeds_rad_s, [630.0, 630.0, 100.0, 0.0])
    sim.set_rotor_command((100.0, 100.0, 100.0, 100.0))
    assert not sim.command_saturated.any()


def test_first_order_motor_lag():
    tau = 0.02
    sim = Simulator(V, SimConfig(ground_enabled=False, motor_time_constant_s=tau))
    sim.set_rotor_command((500.0, 400.0, 300.0, 200.0))
    sim.advance(0.05)
    expected = np.array([500.0, 400.0, 300.0, 200.0]) * (1.0 - math.exp(-0.05 / tau))
    np.testing.assert_allclose(sim.truth().rotor_speeds_rad_s, expected, rtol=1e-7)


def test_rate_limit_without_lag():
    sim = Simulator(V, SimConfig(ground_enabled=False, motor_rate_limit_rad_s2=1000.0))
    sim.set_rotor_command((500.0, 50.0, 0.0, 100.0))
    sim.advance(0.1)
    np.testing.assert_allclose(sim.truth().rotor_speeds_rad_s, [100.0, 50.0, 0.0, 100.0],
                               atol=1e-9)


def test_rate_limit_with_lag():
    sim = Simulator(V, SimConfig(ground_enabled=False, motor_time_constant_s=0.01,
                                 motor_rate_limit_rad_s2=2000.0))
    sim.set_rotor_command((500.0, 500.0, 500.0, 500.0))
    sim.advance(0.1)  # (500 - w) / tau > 2000 while w < 480: 0.24 s would be needed
    np.testing.assert_allclose(sim.truth().rotor_speeds_rad_s, 200.0, rtol=1e-9)


@pytest.mark.parametrize('bad', [(1.0, 2.0, 3.0), (1.0, 2.0, 3.0, 4.0, 5.0),
                                 (math.nan, 0.0, 0.0, 0.0), (0.0, math.inf, 0.0, 0.0),
                                 (0.0, 0.0, -1.0, 0.0), 'abcd', None, ((1.0, 2.0), 3.0)])
def test_invalid_command_raises_and_changes_nothing(bad):
    sim = Simulator(V, FLYING, InitialState(rotor_speeds_rad_s=(W4,) * 4))
    sim.set_rotor_command((700.0, W4, W4, W4))
    sim.advance(0.01)
    before = snapshot(sim)
    with pytest.raises(ValueError):
        sim.set_rotor_command(bad)
    assert snapshot(sim) == before
    sim.advance(0.01)
    assert sim.truth().rotor_speeds_rad_s[0] == 630.0  # the last valid command still holds


@pytest.mark.parametrize('duration', [0.0005, 0.0101, -0.001, math.nan, math.inf, 'x'])
def test_advance_needs_whole_steps(duration):
    sim = Simulator(V, FLYING)
    before = snapshot(sim)
    with pytest.raises(ValueError, match='duration_s'):
        sim.advance(duration)
    assert snapshot(sim) == before


def test_advance_tolerance_and_time_bookkeeping():
    sim = Simulator(V, FLYING)
    assert sim.advance(0.0) == []
    for _ in range(1000):
        sim.advance(0.003 + 1e-11)
    assert sim.time_s == 3.0  # counted in whole steps: no float drift


# ------------------------------------------------------------------------------ faults
def test_fault_acts_exactly_from_an_off_grid_onset():
    """Hover on four rotors; all four propellers lost at 12.3 ms: exact free fall after."""
    onset = 0.0123
    sim = Simulator(V, FLYING, InitialState(position_m=(0.0, 0.0, 5.0),
                                            rotor_speeds_rad_s=(W4,) * 4))
    for motor in (1, 2, 3, 4):
        sim.add_fault(MotorFault(motor, 0.0, onset))
    sim.advance(0.012)
    np.testing.assert_array_equal(sim.effectiveness(), 1.0)
    sim.advance(0.5)
    np.testing.assert_array_equal(sim.effectiveness(), 0.0)
    t = sim.truth()
    fall = sim.time_s - onset
    assert t.position_m[2] == pytest.approx(5.0 - 0.5 * G * fall ** 2, abs=1e-10)
    assert t.velocity_mps[2] == pytest.approx(-G * fall, abs=1e-10)
    # motors still spin: effectiveness is the propeller, not the motor
    np.testing.assert_allclose(t.rotor_speeds_rad_s, W4)


def test_partial_fault_on_one_motor_and_replacement():
    sim = Simulator(V, FLYING, InitialState(rotor_speeds_rad_s=(W4,) * 4))
    sim.add_fault(MotorFault(1, 0.5, 0.1))
    sim.add_fault(MotorFault(1, 0.0, 0.2))  # later fault on motor 1 replaces the first
    sim.add_fault(MotorFault(3, 0.75, 0.15))
    sim.advance(0.1)
    np.testing.assert_array_equal(sim.effectiveness(), [0.5, 1.0, 1.0, 1.0])
    sim.advance(0.05)
    np.testing.assert_array_equal(sim.effectiveness(), [0.5, 1.0, 0.75, 1.0])
    sim.advance(0.05)
    np.testing.assert_array_equal(sim.effectiveness(), [0.0, 1.0, 0.75, 1.0])
    assert len(sim.faults) == 3 and sim.faults[0] == MotorFault(1, 0.5, 0.1)


def test_fault_scales_thrust_and_torque_of_its_motor():
    """Motor 3 (front) at half effectiveness from t = 0: the front loses lift."""
    sim = Simulator(V, FLYING, InitialState(rotor_speeds_rad_s=(W4,) * 4))
    sim.add_fault(MotorFault(3, 0.5, 0.0))
    sim.advance(0.001)
    q = sim.truth().angular_velocity_rad_s
    # front rotor weaker: tau_y = l rho (w1^2 - 0.5 w3^2) > 0 pitches the nose down (+q FLU)
    tau_y = V.arm_length_m * V.thrust_coefficient * 0.5 * W4 ** 2
    assert q[1] == pytest.approx(tau_y / V.inertia_kg_m2[1] * 0.001, rel=1e-3)
    # yaw: front rotor's CCW drag halved, so the net reaction is +0.5 c w^2 about z_FLU
    assert q[2] > 0.0


def test_fault_added_late_applies_from_now():
    sim = Simulator(V, FLYING, InitialState(rotor_speeds_rad_s=(W4,) * 4))
    sim.advance(0.5)
    sim.add_fault(MotorFault(2, 0.0, 0.1))
    np.testing.assert_array_equal(sim.effectiveness(), [1.0, 0.0, 1.0, 1.0])


@pytest.mark.parametrize('kwargs, field', [
    ({'motor': 0, 'effectiveness': 0.0, 'onset_time_s': 0.0}, 'motor'),
    ({'motor': 5, 'effectiveness': 0.0, 'onset_time_s': 0.0}, 'motor'),
    ({'motor': 1.0, 'effectiveness': 0.0, 'onset_time_s': 0.0}, 'motor'),
    ({'motor': 1, 'effectiveness': 1.5, 'onset_time_s': 0.0}, 'effectiveness'),
    ({'motor': 1, 'effectiveness': -0.1, 'onset_time_s': 0.0}, 'effectiveness'),
    ({'motor': 1, 'effectiveness': 0.0, 'onset_time_s': -1.0}, 'onset_time_s'),
    ({'motor': 1, 'effectiveness': 0.0, 'onset_time_s': math.inf}, 'onset_time_s'),
])
def test_motor_fault_validation(kwargs, field):
    with pytest.raises(ValueError, match=field):
        MotorFault(**kwargs)


# ------------------------------------------------------------------------------ ground
def test_touchdown_record_of_a_known_drop():
    """1 m drop, rotors off, drifting at 0.5 m/s, rolled 0.1 rad, spinning at 2 rad/s."""
    vehicle = VehicleParams(friction_coefficients=(0.0, 0.0, 0.0))
    sim = Simulator(vehicle, SimConfig(), InitialState(
        position_m=(0.0, 0.0, 1.0), velocity_mps=(0.5, 0.0, 0.0), roll_rad=0.1,
        angular_velocity_rad_s=(0.0, 0.0, 2.0)))
    found = sim.advance(1.0)
    assert len(found) == 1 and sim.touchdown is found[0]
    td = found[0]
    assert isinstance(td, Touchdown)
    t_impact = math.sqrt(2.0 / G)
    assert td.time_s == pytest.approx(t_impact, abs=1e-9)
    assert td.vertical_speed_mps == pytest.approx(math.sqrt(2.0 * G), abs=1e-9)
    assert td.horizontal_speed_mps == pytest.approx(0.5, abs=1e-12)
    np.testing.assert_allclose(td.position_m, (0.5 * t_impact, 0.0, 0.0), atol=1e-9)
    assert td.tilt_rad == pytest.approx(0.1, abs=1e-12)  # spin about body z keeps the tilt
    assert td.spin_rate_rad_s == pytest.approx(2.0, abs=1e-12)
    t = sim.truth()
    assert t.on_ground
    np.testing.assert_allclose(t.position_m, td.position_m)
    assert not t.velocity_mps.any() and not t.angular_velocity_rad_s.any()
    R = quat_to_rotation_matrix(t.orientation_wxyz)
    assert math.acos(R[2, 2]) == pytest.approx(0.1, abs=1e-9)  # attitude kept, not levelled


def test_no_fall_through_and_rest_then_lift_off():
    sim = Simulator(V, SimConfig(ground_height_m=0.5),
                    InitialState(position_m=(0.0, 0.0, 2.0),
                                 rotor_speeds_rad_s=(0.7 * W4,) * 4))
    for _ in range(300):
        sim.advance(0.01)
        assert sim.truth().position_m[2] >= 0.5
    assert sim.truth().on_ground and len(sim.touchdowns) == 1
    assert sim.touchdown.vertical_speed_mps > 0.0
    sim.set_rotor_command((W4,) * 4)  # exactly the weight: not upward, stays
    assert sim.advance(0.5) == []
    assert sim.truth().on_ground and sim.truth().position_m[2] == 0.5
    sim.set_rotor_command((1.05 * W4,) * 4)  # net force upward: lifts off
    sim.advance(0.5)
    t = sim.truth()
    assert not t.on_ground
    a = G * (1.05 ** 2 - 1.0)
    assert t.position_m[2] == pytest.approx(0.5 + 0.5 * a * 0.5 ** 2, abs=1e-3)
    assert t.velocity_mps[2] == pytest.approx(a * 0.5, abs=1e-2)
    assert len(sim.touchdowns) == 1


def test_start_on_the_ground():
    sim = Simulator(V, SimConfig(), InitialState(position_m=(0.0, 0.0, 0.0)))
    assert sim.truth().on_ground
    sim.advance(0.1)
    assert sim.touchdown is None and sim.truth().position_m[2] == 0.0
    with pytest.raises(ValueError, match='ground_height_m'):
        Simulator(V, SimConfig(), InitialState(position_m=(0.0, 0.0, -0.1)))
    with pytest.raises(ValueError, match='velocity_mps'):
        Simulator(V, SimConfig(), InitialState(position_m=(0.0, 0.0, 0.0),
                                               velocity_mps=(0.0, 0.0, -1.0)))


def test_ground_disabled_lets_it_fall():
    sim = Simulator(V, FLYING, InitialState(position_m=(0.0, 0.0, 0.1)))
    assert sim.advance(1.0) == []
    assert sim.truth().position_m[2] == pytest.approx(0.1 - 0.5 * G, abs=1e-10)


# ------------------------------------------------------------------------------ state
def test_state_helpers_follow_rep103():
    roll, pitch, yaw = 0.2, -0.3, 2.5
    sim = Simulator(V, FLYING, InitialState(velocity_mps=(1.0, 2.0, 3.0), roll_rad=roll,
                                            pitch_rad=pitch, yaw_rad=yaw))
    t = sim.truth()
    assert isinstance(t, State)
    np.testing.assert_allclose(t.euler_rpy_rad(), (roll, pitch, yaw), atol=1e-12)
    # the paper's R_b (Sec. II) with phi, theta, psi = roll, pitch, yaw is Rz Ry Rx
    cf, sf, ct, st, cp, sp = (math.cos(roll), math.sin(roll), math.cos(pitch),
                              math.sin(pitch), math.cos(yaw), math.sin(yaw))
    R_b = np.array([[ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp],
                    [ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp],
                    [-st, sf * ct, cf * ct]])
    np.testing.assert_allclose(t.rotation_matrix(), R_b, atol=1e-12)
    np.testing.assert_allclose(t.velocity_body_mps(), R_b.T @ (1.0, 2.0, 3.0), atol=1e-12)
    with pytest.raises(ValueError):
        t.position_m[0] = 1.0  # read-only copies: truth cannot be edited through a State


# ------------------------------------------------------------------------------ config
@pytest.mark.parametrize('kwargs, field', [
    ({'physics_dt_s': 0.0}, 'physics_dt_s'), ({'physics_dt_s': 0.05}, 'physics_dt_s'),
    ({'physics_dt_s': math.nan}, 'physics_dt_s'),
    ({'gyroscopic_model': 'nope'}, 'gyroscopic_model'),
    ({'motor_time_constant_s': -0.1}, 'motor_time_constant_s'),
    ({'motor_time_constant_s': 0.0005}, 'motor_time_constant_s'),
    ({'motor_rate_limit_rad_s2': 0.0}, 'motor_rate_limit_rad_s2'),
    ({'motor_rate_limit_rad_s2': math.nan}, 'motor_rate_limit_rad_s2'),
    ({'ground_enabled': 1}, 'ground_enabled'), ({'ground_height_m': math.inf}, 'ground_height_m'),
    ({'noise': {}}, 'noise'), ({'seed': -1}, 'seed'), ({'seed': 1.5}, 'seed'),
])
def test_sim_config_validation_names_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        SimConfig(**kwargs)


@pytest.mark.parametrize('field', ['position_variance_m2', 'velocity_variance_m2_s2',
                                   'orientation_variance_rad2',
                                   'angular_velocity_variance_rad2_s2'])
def test_noise_config_validation_names_the_field(field):
    with pytest.raises(ValueError, match=field):
        NoiseConfig(**{field: -1e-3})


@pytest.mark.parametrize('kwargs, field', [
    ({'position_m': (0.0, 0.0)}, 'position_m'), ({'roll_rad': math.nan}, 'roll_rad'),
    ({'rotor_speeds_rad_s': (0.0, 0.0, -1.0, 0.0)}, 'rotor_speeds_rad_s'),
    ({'angular_velocity_rad_s': (0.0, math.inf, 0.0)}, 'angular_velocity_rad_s'),
])
def test_initial_state_validation_names_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        InitialState(**kwargs)


def test_initial_rotor_speed_above_max_is_refused():
    with pytest.raises(ValueError, match='rotor_speeds_rad_s'):
        Simulator(V, FLYING, InitialState(rotor_speeds_rad_s=(700.0, 0.0, 0.0, 0.0)))


def test_config_from_mapping():
    cfg = SimConfig.from_mapping({'physics_dt_s': 0.002, 'gyroscopic_model': 'consistent',
                                  'noise': {'position_variance_m2': 1e-4}})
    assert cfg.gyroscopic_model is GyroscopicModel.CONSISTENT
    assert cfg.noise.position_variance_m2 == 1e-4
    with pytest.raises(ValueError, match="'dt'"):
        SimConfig.from_mapping({'dt': 0.001})
    with pytest.raises(ValueError, match="'position_variance'"):
        NoiseConfig.from_mapping({'position_variance': 0.1})


def test_hold_lets_time_pass_with_the_vehicle_still_then_physics_resumes():
    """A vehicle held on a stand at 1 m: the time runs, it does not fall; released, it does."""
    sim = Simulator(V, SimConfig(), InitialState(position_m=(0.0, 0.0, 1.0)))
    sim.hold(0.5)
    truth = sim.truth()
    assert sim.time_s == pytest.approx(0.5)
    np.testing.assert_array_equal(truth.position_m, [0.0, 0.0, 1.0])
    np.testing.assert_array_equal(truth.velocity_mps, [0.0, 0.0, 0.0])
    assert sim.touchdowns == ()
    sim.advance(0.1)
    assert sim.truth().position_m[2] == pytest.approx(1.0 - 0.5 * G * 0.1**2, abs=1e-9)
    with pytest.raises(ValueError, match='whole number of physics steps'):
        sim.hold(0.0005)
