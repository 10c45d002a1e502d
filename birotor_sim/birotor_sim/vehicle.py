"""
Vehicle parameters and rotor geometry of the simulated quadrotor/birotor.

The defaults are the Asctech Pelican of Lippiello, Ruggiero, Serra (2014), Sec. IV-A. The rotor
layout (positions in base_link/FLU, spin directions) is the one of docs/conventions.md; the
mixer of (3) is computed from it in :mod:`birotor_sim.dynamics`, never typed in.
"""

from collections.abc import Mapping
from dataclasses import dataclass, fields
import math
from numbers import Integral
from pathlib import Path
from typing import Any

import numpy as np

from birotor_node_kit.validation import (
    check_real,
    check_real_tuple,
    finite_non_negative,
    finite_positive,
)

N_ROTORS = 4

# Motor i + 1 sits at arm_length_m * MOTOR_DIRECTIONS_FLU[i] in base_link (FLU):
# 1 back, 2 left, 3 front, 4 right (docs/conventions.md, table 'Motors').
MOTOR_DIRECTIONS_FLU = ((-1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (1.0, 0.0, 0.0), (0.0, -1.0, 0.0))

# Spin of motor i + 1 seen from above: +1 counter-clockwise (about +z_FLU), -1 clockwise.
# The reaction torque on the body is opposite to the spin: -spin * c * w^2 about z_FLU.
MOTOR_SPIN_DIRECTIONS = (1.0, -1.0, 1.0, -1.0)


@dataclass(frozen=True)
class VehicleParams:
    """
    Physical parameters of the vehicle (SI units, body frame base_link/FLU).

    Defaults: Asctech Pelican, Lippiello et al. (2014) Sec. IV-A. Symbols of the paper:
    m, I_b = diag(I_x, I_y, I_z), l, rho_u, c, I_p, max w_i, F_o, g.
    """

    mass_kg: float = 1.2
    inertia_kg_m2: tuple[float, float, float] = (3.4e-3, 3.4e-3, 4.7e-3)
    arm_length_m: float = 0.21
    thrust_coefficient: float = 1.8e-5  # rho_u, N s^2 / rad^2
    drag_torque_coefficient: float = 8.0e-7  # c, N m s^2 / rad^2
    rotor_inertia_kg_m2: float = 3.4e-5  # I_p
    max_rotor_speed_rad_s: float = 630.0
    friction_coefficients: tuple[float, float, float] = (0.0, 0.0, 7.0e-2)  # F_o, N m s
    gravity_mps2: float = 9.81

    def __post_init__(self) -> None:
        pos, nonneg = 'a finite number > 0', 'a finite number >= 0'
        for name in ('mass_kg', 'arm_length_m', 'thrust_coefficient', 'max_rotor_speed_rad_s'):
            object.__setattr__(self, name,
                               check_real(name, getattr(self, name), pos, finite_positive))
        for name in ('drag_torque_coefficient', 'rotor_inertia_kg_m2', 'gravity_mps2'):
            object.__setattr__(self, name,
                               check_real(name, getattr(self, name), nonneg, finite_non_negative))
        inertia = check_real_tuple('inertia_kg_m2', self.inertia_kg_m2, 3, pos, finite_positive)
        ix, iy, iz = inertia
        if ix + iy < iz or iy + iz < ix or iz + ix < iy:
            raise ValueError('inertia_kg_m2 must satisfy the triangle inequality of a rigid body '
                             f'(each principal moment <= sum of the other two), got {inertia!r}')
        object.__setattr__(self, 'inertia_kg_m2', inertia)
        object.__setattr__(self, 'friction_coefficients',
                           check_real_tuple('friction_coefficients', self.friction_coefficients,
                                            3, nonneg, finite_non_negative))

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> 'VehicleParams':
        """
        Build from a dict such as the `vehicle` block of config/pelican.yaml.

        Missing keys keep their defaults; an unknown key raises ValueError naming it; lists are
        accepted for the 3-vectors.
        """
        known = {f.name for f in fields(cls)}
        for key in data:
            if key not in known:
                raise ValueError(f'unknown vehicle parameter {key!r} (known: {sorted(known)})')
        return cls(**dict(data))

    def hover_rotor_speed_rad_s(self, n_rotors: int) -> float:
        """
        Rotor speed (rad/s) at which n_rotors equal, level rotors carry the weight.

        From (3a)/(4a): n rho_u w^2 = m g. n_rotors = 4 for the quadrotor, 2 for the birotor.
        """
        if not isinstance(n_rotors, Integral) or isinstance(n_rotors, bool) or not (
                1 <= n_rotors <= N_ROTORS):
            raise ValueError(f'n_rotors must be an integer in [1, {N_ROTORS}], got {n_rotors!r}')
        return math.sqrt(self.mass_kg * self.gravity_mps2 / (n_rotors * self.thrust_coefficient))

    def motor_positions_flu_m(self) -> np.ndarray:
        """Positions of motors 1..4 in base_link (FLU), metres, shape (4, 3) (conventions.md)."""
        return self.arm_length_m * np.array(MOTOR_DIRECTIONS_FLU)


def load_vehicle_params(path: str | Path) -> VehicleParams:
    """
    Read VehicleParams from a ROS 2 parameters file (e.g. birotor_sim/config/pelican.yaml).

    The file holds `<node name or /**>: ros__parameters: vehicle: {...}`; only the `vehicle`
    block is read (other parameters of the node may sit beside it). With several node
    entries, the first that has a `vehicle` block is used.
    """
    import yaml  # only needed here; keeps the core importable without PyYAML

    with open(path, encoding='utf-8') as stream:
        document = yaml.safe_load(stream)
    if not isinstance(document, dict):
        raise ValueError(f'{path}: not a ROS 2 parameters file (top level is not a mapping)')
    for node_name, entry in document.items():
        params = entry.get('ros__parameters') if isinstance(entry, dict) else None
        if isinstance(params, dict) and isinstance(params.get('vehicle'), dict):
            return VehicleParams.from_mapping(params['vehicle'])
        if params is None:
            raise ValueError(f'{path}: entry {node_name!r} has no ros__parameters mapping')
    raise ValueError(f'{path}: no ros__parameters.vehicle block found')
