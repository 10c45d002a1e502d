"""
The emergency law's region of attraction after a late detection: the plant and the law only.

Region of attraction, in the shape of PX4's AttitudeControlConvergenceTest but with the
birotor plant (consistent gyroscopic term, motors 2 and 4 off): from a grid of initial tilts
(0, 30, 60 deg, eight directions) and body rates, the momentum-aware LQR holding the initial
position must right the vehicle without flipping (thrust axis never past 90 deg from the
vertical) and end recovered (the mode manager's thresholds) within 5 s. The rate about the
uncontrolled axis (roll, with 2 and 4 off) is stopped only through the gyroscopic coupling of
the controlled torque, so its bound shrinks with the tilt (measured, tilting further away
about the roll axis: 11 rad/s at 0 deg, 8 at 30 deg, 4 at 60 deg; less with the tilt about a
diagonal): the grid holds 10, 6 and 2 rad/s there, 10 rad/s about the controlled axis and
+-10 rad/s of spin.
"""

import math

import numpy as np
from odometry_samples import odometry_at
import pytest

from birotor_control.controller_parameters import make_emergency_controller
from birotor_control.frames import paper_reference_from_rep103, paper_state_from_rep103
from birotor_control.mode_manager import ModeManagerConfig, is_recovered
from birotor_control.momentum_law import LqrWeights
from birotor_control.params import BirotorGains, ModelParams
from birotor_node_kit.shared_parameters import GyroscopicModel
from birotor_sim.rotations import quat_from_rotation_vector, quat_to_rotation_matrix
from birotor_sim.simulator import InitialState, MotorFault, SimConfig, Simulator
from birotor_sim.vehicle import VehicleParams


def _model(vehicle: VehicleParams) -> ModelParams:
    return ModelParams.from_mapping({f: getattr(vehicle, f) for f in
                                     vehicle.__dataclass_fields__})


def settle_from(tilt_deg: float, direction_deg: float, rates_flu, lag_s: float = 0.0,
                duration_s: float = 5.0) -> tuple[float, bool]:
    """(max tilt [deg], ended recovered) of the birotor (2, 4 off) released tilted by tilt_deg
    about the horizontal axis at direction_deg (0 = body x: a roll) with body rates (FLU)."""
    vehicle = VehicleParams()
    model = _model(vehicle)
    law = make_emergency_controller('momentum', model, BirotorGains(), 2,
                                    LqrWeights(motor_time_constant_s=lag_s))
    a = math.radians(direction_deg)
    q = quat_from_rotation_vector(np.array([math.cos(a), math.sin(a), 0.0])
                                  * math.radians(tilt_deg))
    R = quat_to_rotation_matrix(q)
    roll, pitch = math.atan2(R[2, 1], R[2, 2]), -math.asin(max(-1.0, min(1.0, R[2, 0])))
    w = vehicle.hover_rotor_speed_rad_s(2)
    sim = Simulator(vehicle, SimConfig(gyroscopic_model=GyroscopicModel.CONSISTENT,
                                       ground_enabled=False, motor_time_constant_s=lag_s),
                    InitialState(position_m=(0.0, 0.0, 10.0), roll_rad=roll, pitch_rad=pitch,
                                 angular_velocity_rad_s=tuple(rates_flu),
                                 rotor_speeds_rad_s=(w, 0.0, w, 0.0)))
    sim.add_fault(MotorFault(2, 0.0, 0.0))
    hold = paper_reference_from_rep103((0.0, 0.0, 10.0), (0, 0, 0), (0, 0, 0), (0, 0, 0))
    max_tilt = 0.0
    config = ModeManagerConfig()
    for _ in range(int(round(duration_s / 0.01))):
        m = sim.measure()
        state = paper_state_from_rep103(m.position_m, m.velocity_mps, m.orientation_wxyz,
                                        m.angular_velocity_rad_s)
        max_tilt = max(max_tilt, math.degrees(math.acos(max(-1.0, min(1.0, state.R[2, 2])))))
        sim.set_rotor_command(law.update(state, hold).rotor_speeds_rad_s)
        sim.advance(0.01)
    m = sim.measure()
    # recovered as the mode manager judges it, the speed aside (the hold point is metres off
    # after such a start; what is tested here is the attitude)
    sample = odometry_at(m.time_s, tuple(m.position_m), (0.0, 0.0, 0.0),
                         tuple(m.orientation_wxyz), tuple(m.angular_velocity_rad_s))
    return max_tilt, is_recovered(sample, config)


def _grid():
    cases = []
    for tilt, uncontrolled in ((0.0, 10.0), (30.0, 6.0), (60.0, 2.0)):
        directions = (0.0,) if tilt == 0.0 else tuple(range(0, 360, 45))
        rates = ((0.0, 0.0, 0.0), (0.0, 10.0, 0.0), (0.0, -10.0, 0.0), (0.0, 0.0, 10.0),
                 (0.0, 0.0, -10.0), (uncontrolled, 0.0, 0.0), (-uncontrolled, 0.0, 0.0))
        cases += [(tilt, d, r) for d in directions for r in rates]
    return cases


def test_region_of_attraction_rights_the_vehicle_without_flipping():
    failures = []
    worst = 0.0
    for tilt, direction, rates in _grid():
        max_tilt, recovered = settle_from(tilt, direction, rates)
        worst = max(worst, max_tilt)
        if max_tilt >= 90.0 or not recovered:
            failures.append((tilt, direction, rates, round(max_tilt, 1), recovered))
    assert failures == []
    assert worst > 60.0  # the grid reaches the edge: the test can fail


def test_region_of_attraction_edge_is_where_measured():
    """Past the bound on the uncontrolled axis the vehicle does go over (10 rad/s at 60 deg,
    tilting further): the bound above is the law's, not the test's."""
    max_tilt, _ = settle_from(60.0, 0.0, (10.0, 0.0, 0.0), duration_s=1.5)
    assert max_tilt > 90.0


@pytest.mark.parametrize('lag_s', [0.01, 0.03])
def test_region_of_attraction_with_motor_lag(lag_s):
    """The switch state of a 50 ms late announcement (~11 deg, ~7 rad/s of roll) and
    stronger ones, with the lag in the plant and in the design (recovered within 6 s)."""
    for tilt, rates in ((11.0, (7.0, 0.0, 0.0)), (30.0, (6.0, 0.0, -8.0)),
                        (30.0, (0.0, 10.0, 0.0))):
        max_tilt, recovered = settle_from(tilt, 0.0, rates, lag_s=lag_s, duration_s=6.0)
        assert max_tilt < 90.0 and recovered, (tilt, rates, max_tilt)
