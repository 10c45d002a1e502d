"""params.py: validated configuration; one vehicle YAML for the simulator and the controller."""

from dataclasses import fields
import math
from pathlib import Path

import pytest

from birotor_control.params import BirotorGains, ModelParams, NominalGains

REPO = Path(__file__).resolve().parents[2]


def test_model_defaults_are_the_papers():
    m = ModelParams()
    assert (m.mass_kg, m.inertia_kg_m2, m.arm_length_m) == (1.2, (3.4e-3, 3.4e-3, 4.7e-3), 0.21)
    assert (m.thrust_coefficient, m.drag_torque_coefficient) == (1.8e-5, 8e-7)
    assert (m.rotor_inertia_kg_m2, m.max_rotor_speed_rad_s, m.gravity_mps2) == (3.4e-5, 630, 9.81)


def test_field_names_match_the_simulators_vehicle():
    vehicle = pytest.importorskip('birotor_sim.vehicle')
    sim_names = {f.name for f in fields(vehicle.VehicleParams)}
    assert {f.name for f in fields(ModelParams)} == sim_names - {'friction_coefficients'}
    v = vehicle.VehicleParams()
    m = ModelParams.from_mapping({name: getattr(v, name) for name in sim_names})
    assert m == ModelParams()


def test_reads_the_vehicle_yaml():
    yaml = pytest.importorskip('yaml')
    path = REPO / 'birotor_sim' / 'config' / 'pelican.yaml'
    if not path.exists():
        pytest.skip('birotor_sim/config/pelican.yaml not there')
    document = yaml.safe_load(path.read_text())
    block = next(iter(document.values()))['ros__parameters']['vehicle']
    assert 'friction_coefficients' in block
    assert ModelParams.from_mapping(block) == ModelParams()


def test_unknown_key_is_refused():
    with pytest.raises(ValueError, match='unknown'):
        ModelParams.from_mapping({'mass': 1.0})
    with pytest.raises(ValueError, match='unknown'):
        BirotorGains.from_mapping({'kp': 1.0})


@pytest.mark.parametrize('field,value', [
    ('mass_kg', 0.0), ('mass_kg', math.nan), ('arm_length_m', -1.0),
    ('thrust_coefficient', math.inf), ('max_rotor_speed_rad_s', 0.0),
    ('rotor_inertia_kg_m2', -1e-6), ('inertia_kg_m2', (1.0, 1.0)),
    ('inertia_kg_m2', (1.0, 0.0, 1.0)),
])
def test_model_validation_names_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        ModelParams(**{field: value})


def test_gains_defaults_are_the_papers():
    g = BirotorGains()
    assert (g.k_pz, g.k_dz, g.k_iz, g.k_b, g.k_v) == (100, 10, 0.01, 4, 0.1)
    assert (g.k_ptheta, g.k_dtheta, g.k_itheta, g.control_period_s) == (64, 17.6, 100, 0.01)


@pytest.mark.parametrize('field,value', [
    ('k_pz', 0.0), ('k_b', -1.0), ('k_v', math.nan), ('k_iz', -0.1),
    ('filter_cutoff_rad_s', 400.0), ('filter_damping', 0.0), ('max_tilt_rad', 1.5),
    ('control_period_s', 0.0),
])
def test_gains_validation_names_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        BirotorGains(**{field: value})


def test_gains_refuse_an_unstable_integral():
    with pytest.raises(ValueError, match='Routh'):
        BirotorGains(k_itheta=2000.0)


def test_nominal_gains_validation():
    assert NominalGains.from_mapping({'position_gain': 4.0}).position_gain == 4.0
    with pytest.raises(ValueError, match='attitude_gain'):
        NominalGains(attitude_gain=(1.0, 1.0))
    with pytest.raises(ValueError, match='velocity_gain'):
        NominalGains(velocity_gain=0.0)


def test_nominal_roll_pitch_capped_for_the_motor_lag():
    from birotor_control.params import LAG_BANDWIDTH_FACTOR

    free = NominalGains()
    assert free.lag_limited_gains() == (free.attitude_gain, free.angular_rate_gain)
    k_r, k_w = NominalGains(motor_time_constant_s=0.03).lag_limited_gains()
    cap = LAG_BANDWIDTH_FACTOR / 0.03
    assert k_r[0] == pytest.approx(cap**2) and k_r[1] == pytest.approx(cap**2)
    assert k_w[0] / (2 * cap) == pytest.approx(free.angular_rate_gain[0] / (2 * 40.0))
    assert k_r[2] == free.attitude_gain[2] and k_w[2] == free.angular_rate_gain[2]
    # 10 ms: the cap (90 rad/s) is above 40 rad/s, nothing changes
    assert NominalGains(motor_time_constant_s=0.01).lag_limited_gains()[0] == free.attitude_gain
    with pytest.raises(ValueError, match='motor_time_constant_s'):
        NominalGains(motor_time_constant_s=-1.0)
