"""Vehicle parameters: Pelican defaults, the YAML file, validation naming the field."""

import math
from pathlib import Path

import pytest

from birotor_sim.vehicle import VehicleParams, load_vehicle_params

CONFIG = Path(__file__).resolve().parents[1] / 'config' / 'pelican.yaml'


def test_defaults_are_the_pelican_of_sec_iv_a():
    v = VehicleParams()
    assert v.mass_kg == 1.2
    assert v.inertia_kg_m2 == (3.4e-3, 3.4e-3, 4.7e-3)
    assert v.arm_length_m == 0.21
    assert v.thrust_coefficient == 1.8e-5
    assert v.drag_torque_coefficient == 8e-7
    assert v.rotor_inertia_kg_m2 == 3.4e-5
    assert v.max_rotor_speed_rad_s == 630.0
    assert v.friction_coefficients == (0.0, 0.0, 7e-2)
    assert v.gravity_mps2 == 9.81


def test_yaml_file_matches_the_defaults():
    assert load_vehicle_params(CONFIG) == VehicleParams()


def test_yaml_file_is_a_ros2_params_file(tmp_path):
    text = CONFIG.read_text()
    assert text.count('/**:') == 1 and 'ros__parameters:' in text
    other = tmp_path / 'other.yaml'
    other.write_text('simulator:\n  ros__parameters:\n    physics_dt_s: 0.001\n'
                     '    vehicle:\n      mass_kg: 2.0\n')
    assert load_vehicle_params(other).mass_kg == 2.0
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**:\n  ros__parameters:\n    vehicle:\n      mass: 2.0\n')
    with pytest.raises(ValueError, match="'mass'"):
        load_vehicle_params(bad)


def test_hover_rotor_speed():
    v = VehicleParams()
    assert v.hover_rotor_speed_rad_s(4) == pytest.approx(math.sqrt(1.2 * 9.81 / (4 * 1.8e-5)))
    w2 = v.hover_rotor_speed_rad_s(2)
    assert w2 == pytest.approx(571.839, abs=1e-3)
    assert w2 < v.max_rotor_speed_rad_s  # the birotor can hover without saturating
    for n in (0, 5, 2.0, True):
        with pytest.raises(ValueError, match='n_rotors'):
            v.hover_rotor_speed_rad_s(n)


def test_from_mapping_accepts_lists_and_rejects_unknown_keys():
    v = VehicleParams.from_mapping({'mass_kg': 1.0, 'inertia_kg_m2': [1e-3, 1e-3, 1.5e-3]})
    assert v.mass_kg == 1.0 and v.inertia_kg_m2 == (1e-3, 1e-3, 1.5e-3)
    with pytest.raises(ValueError, match="'arm_length'"):
        VehicleParams.from_mapping({'arm_length': 0.2})


@pytest.mark.parametrize('field, value', [
    ('mass_kg', 0.0), ('mass_kg', -1.0), ('mass_kg', math.nan), ('mass_kg', '1.2'),
    ('mass_kg', True), ('arm_length_m', math.inf), ('thrust_coefficient', 0.0),
    ('drag_torque_coefficient', -1e-7), ('rotor_inertia_kg_m2', -1e-6),
    ('max_rotor_speed_rad_s', 0.0), ('gravity_mps2', -9.81),
    ('inertia_kg_m2', (1e-3, 1e-3)), ('inertia_kg_m2', (1e-3, 0.0, 1e-3)),
    ('inertia_kg_m2', (1e-3, 1e-3, 3e-3)), ('friction_coefficients', (0.0, -1.0, 0.0)),
    ('friction_coefficients', 0.07),
])
def test_validation_names_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        VehicleParams(**{field: value})


def test_yaml_string_number_is_refused(tmp_path):
    # PyYAML (YAML 1.1) reads 8e-7 without a '.' as a string: refuse it instead of crashing
    f = tmp_path / 'v.yaml'
    f.write_text('/**:\n  ros__parameters:\n    vehicle:\n      drag_torque_coefficient: 8e-7\n')
    with pytest.raises(ValueError, match='drag_torque_coefficient'):
        load_vehicle_params(f)
