"""The mode manager with the failure detector: announced and unannounced faults.

The mode manager core is stepped as the node steps it (on the odometry of step k, at
t_k + lookahead T) by a closed loop of the simulator and the nominal law; it is given the
measured attitude and rates and the previous step's command, never the fault.
"""

import math

import numpy as np
from odometry_samples import odometry_at
import pytest

from birotor_control.failure_detector import Cause, Decision
from birotor_control.frames import (
    paper_reference_from_rep103,
    paper_state_from_rep103,
    yaw_paper_from_odom,
)
from birotor_control.mode_manager import (
    FlightModeId,
    ModeManager,
    ModeManagerConfig,
    RotorCommandSample,
    ScheduledFault,
    TransitionReason,
)
from birotor_control.nominal_law import NominalController
from birotor_control.params import ModelParams, NominalGains
from birotor_node_kit.shared_parameters import LOOKAHEAD_PERIODS
from birotor_sim.simulator import (
    MotorFault,
    NoiseConfig,
)
from birotor_sim.vehicle import VehicleParams
from birotor_tools.detector_loop import detector_config, hovering_simulator

T = 0.01
NO_NOISE = NoiseConfig()


def _fly(config: ModeManagerConfig, fault: ScheduledFault | None, duration_s: float,
         noise: NoiseConfig = NO_NOISE, seed: int = 0, command_lag: int = 1,
         start_z: float = 1.5):
    """Hover with the nominal law; return the statuses by step time (t_k + lookahead T)."""
    model = ModelParams()
    law = NominalController(model, NominalGains())
    sim = hovering_simulator(VehicleParams(), (0.0, 0.0, start_z), noise, seed)
    if fault is not None:
        sim.add_fault(MotorFault(fault.motor, fault.effectiveness, fault.onset_time_s))
    manager = ModeManager(config)
    commands: dict[int, np.ndarray] = {}
    statuses = []
    for k in range(int(round(duration_s / T))):
        t = k * T
        meas = sim.measure()
        odometry = odometry_at(t, tuple(meas.position_m), tuple(meas.velocity_mps),
                               tuple(meas.orientation_wxyz),
                               tuple(meas.angular_velocity_rad_s))
        previous = k - command_lag
        command = (RotorCommandSample(previous * T, tuple(commands[previous]))
                   if previous in commands else None)
        statuses.append(manager.step(t + LOOKAHEAD_PERIODS * T, odometry, rotor_command=command))
        state = paper_state_from_rep103(meas.position_m, meas.velocity_mps,
                                        meas.orientation_wxyz, meas.angular_velocity_rad_s)
        reference = paper_reference_from_rep103(np.array([0.0, 0.0, start_z]), np.zeros(3),
                                                np.zeros(3), np.zeros(3))
        out = law.update(state, reference, yaw_paper_from_odom(0.0))
        commands[k] = np.asarray(out.rotor_speeds_rad_s, dtype=float)
        sim.set_rotor_command(commands[k])
        sim.advance(T)
    return manager, statuses


def _config(annunciated: bool, fault: ScheduledFault, latency_s: float = 0.01,
            noise: NoiseConfig = NO_NOISE) -> ModeManagerConfig:
    return ModeManagerConfig(control_period_s=T, detection_latency_s=latency_s,
                             scheduled_faults=(fault,), faults_annunciated=annunciated,
                             detector=detector_config(noise), failsafe_disarm_s=math.inf)


def _first_switch(statuses):
    return next(s for s in statuses if s.mode != FlightModeId.NOMINAL)


@pytest.mark.parametrize('motor', [1, 2, 3, 4])
def test_unannounced_failure_is_switched_by_the_detector(motor):
    fault = ScheduledFault(motor, 0.0, 1.004)
    noise = NoiseConfig.paper_case_b()
    manager, statuses = _fly(_config(False, fault, noise=noise), fault, 1.2, noise=noise,
                             seed=motor)
    switch = _first_switch(statuses)
    assert switch.mode == FlightModeId.FAILURE_DETECTED
    assert switch.failed_motor == motor
    assert 'residual detector' in switch.detail
    detector = switch.detector
    assert detector.decision == Decision.FAILURE and detector.motor == motor
    decided = detector.decision_time_s
    assert 0.0 < decided - fault.onset_time_s <= 0.03
    # the mode decided on odometry t_k applies from t_k + lookahead T
    assert switch.time_s == pytest.approx(decided + LOOKAHEAD_PERIODS * T)
    after = [s for s in statuses if s.time_s > switch.time_s][0]
    assert after.mode == FlightModeId.EMERGENCY_LANDING and after.plan_request
    assert after.motors_off[motor - 1]


def test_announced_failure_keeps_the_oracle_and_the_detector_monitors():
    """With a 100 ms announcement latency the detector knows first but does not switch."""
    fault = ScheduledFault(2, 0.0, 1.0)
    manager, statuses = _fly(_config(True, fault, latency_s=0.1), fault, 1.3)
    switch = _first_switch(statuses)
    assert switch.time_s == pytest.approx(1.1)
    assert 'residual detector' not in switch.detail
    earlier = [s for s in statuses if s.time_s < switch.time_s]
    assert any(s.detector.decision == Decision.FAILURE and s.detector.motor == 2
               for s in earlier)
    assert all(s.mode == FlightModeId.NOMINAL for s in earlier)


def test_unannounced_fault_is_not_switched_by_the_oracle():
    fault = ScheduledFault(3, 0.0, 1.0)
    config = ModeManagerConfig(control_period_s=T, scheduled_faults=(fault,),
                               faults_annunciated=False, detector=detector_config(NoiseConfig()))
    manager = ModeManager(config)
    for k in range(200):  # no rotor command: the detector cannot predict, nobody finds it
        status = manager.step(k * T, odometry_at(k * T, (0.0, 0.0, 1.5), (0.0, 0.0, 0.0)))
    assert status.mode == FlightModeId.NOMINAL
    assert status.detector.decision == Decision.WAITING
    assert status.detector.cause == Cause.INVALID_INPUT
    assert not any(t.reason == TransitionReason.FAULT_DETECTED for t in manager.history)


def test_a_command_of_the_wrong_step_is_not_used():
    """A command two steps old is not the one held over the period: the detector waits."""
    fault = ScheduledFault(2, 0.0, 1.0)
    _manager, statuses = _fly(_config(False, fault), fault, 1.2, command_lag=2)
    assert all(s.mode == FlightModeId.NOMINAL for s in statuses)
    assert {s.detector.decision for s in statuses[3:]} == {Decision.WAITING}


def test_no_detection_below_the_minimum_height():
    fault = ScheduledFault(2, 0.0, 0.5)
    config = _config(False, fault)
    _manager, statuses = _fly(config, fault, 0.7, start_z=0.05)
    assert all(s.mode == FlightModeId.NOMINAL for s in statuses)
    assert statuses[-1].detector.decision == Decision.DISABLED


def test_unannounced_needs_a_detector():
    with pytest.raises(ValueError, match='faults_annunciated'):
        ModeManagerConfig(faults_annunciated=False)
    with pytest.raises(ValueError, match='detector'):
        ModeManagerConfig(detector='on')
