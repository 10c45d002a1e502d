"""The parameters several nodes must agree on, declared by each from one row here.

* ``vehicle.*``: one vehicle file (e.g. birotor_sim/config/pelican.yaml) feeds the simulator
  (the truth) and the controller (its design model), so both nodes declare the same names,
  descriptions and ranges from this one table. The defaults come from the calling core's
  dataclass, so no number is written twice here.
* the gyroscopic model: the simulator's truth (``gyroscopic_model``), the momentum law's
  design model (``momentum.gyroscopic_setting``) and the failure detector's model
  (``detector.gyroscopic_model``) name the same choice with :class:`GyroscopicModel`;
* ``lookahead_periods``: the mode manager decides the mode of step k + n on the odometry of
  step k, and the planner plans from the odometry stamped n periods before the heartbeat; the
  controller accepts inputs stamped up to :data:`MAX_LOOKAHEAD_PERIODS` periods ahead.
"""

from collections.abc import Mapping
import enum
from typing import Any

from birotor_node_kit.parameters import ParameterSpec


class GyroscopicModel(str, enum.Enum):
    """Rotor angular momentum h_r in (1b) (docs/conventions.md, 'Gyroscopic term').

    PAPER: (1b) as printed, g_a = I_p S(w) e3_FRD (w1 + w2 + w3 + w4), i.e.
    h_r = -I_p (w1 + w2 + w3 + w4) e3_FLU. CONSISTENT: from the spin directions that give (3d)
    (rotors 1, 3 about +z_FLU, 2, 4 about -z_FLU), h_r = I_p (w1 - w2 + w3 - w4) e3_FLU.
    """

    PAPER = 'paper'
    CONSISTENT = 'consistent'

    def rotor_momentum_signs_flu(self) -> tuple[float, float, float, float]:
        """s_i of h_r = I_p sum_i s_i w_i e3_FLU, motors 1..4."""
        if self is GyroscopicModel.CONSISTENT:
            return (1.0, -1.0, 1.0, -1.0)
        return (-1.0, -1.0, -1.0, -1.0)


#: The default lookahead n, in control periods, of the mode manager and the planner.
LOOKAHEAD_PERIODS = 2
#: The largest lookahead either accepts (the controller's window for inputs stamped ahead).
MAX_LOOKAHEAD_PERIODS = 10

#: One row for both tables (mode manager, planner): the two must agree.
LOOKAHEAD_PARAMETER = ParameterSpec(
    'lookahead_periods', LOOKAHEAD_PERIODS,
    'the mode decided on the odometry of step k applies from step k + this (a heartbeat '
    'stamped s was decided on the odometry stamped s - lookahead_periods * control_period_s); '
    'the mode manager and the planner must use the same value', '', 1, MAX_LOOKAHEAD_PERIODS)

_ROWS = (
    # name, description, unit, minimum, maximum, length
    ('mass_kg', 'vehicle mass m', 'kg', 1e-3, 1e3, None),
    ('inertia_kg_m2', 'principal inertia (I_x, I_y, I_z) about the body axes', 'kg m^2',
     1e-9, 1e3, 3),
    ('arm_length_m', 'distance of each rotor from the centre of mass (l)', 'm', 1e-3, 10.0,
     None),
    ('thrust_coefficient', 'rotor thrust per squared speed (rho_u, paper (3))',
     'N s^2/rad^2', 1e-12, 1.0, None),
    ('drag_torque_coefficient', 'rotor drag torque per squared speed (c, paper (3d))',
     'N m s^2/rad^2', 0.0, 1.0, None),
    ('rotor_inertia_kg_m2', 'inertia of one rotor about its axis (I_p)', 'kg m^2', 0.0, 1.0,
     None),
    ('max_rotor_speed_rad_s', 'rotor speed limit', 'rad/s', 1.0, 1e5, None),
    ('friction_coefficients', 'rotational air friction F_o diagonal (paper (1b))', 'N m s',
     0.0, 1e3, 3),
    ('gravity_mps2', 'gravitational acceleration g', 'm/s^2', 0.0, 100.0, None),
)

#: Every name of a vehicle file: a node given the file may read only some of them.
VEHICLE_PARAMETER_NAMES = frozenset(f'vehicle.{row[0]}' for row in _ROWS)


def vehicle_parameter_table(defaults: Mapping[str, Any]) -> tuple[ParameterSpec, ...]:
    """ParameterSpecs 'vehicle.<field>' for the fields present in defaults (read only)."""
    table = []
    for name, description, unit, low, high, length in _ROWS:
        if name not in defaults:
            continue
        value = defaults[name]
        default = [float(v) for v in value] if length else float(value)
        table.append(ParameterSpec(f'vehicle.{name}', default, description, unit, low, high,
                                   length=length))
    return tuple(table)
