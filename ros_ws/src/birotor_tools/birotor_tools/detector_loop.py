"""
Closed loop of the nominal four-rotor law with the simulator and the failure detector (no ROS).

One loop for the detector's closed-loop tests (ros_ws/src/birotor_tools/test) and its
false-alarm benchmark (ros_ws/tools/detector_campaign.py). Every control period
(10 ms): the simulator's measurement is given to the detector with the command of the period
that just ended, the nominal law (Lee et al.) computes the next command, a disturbance may scale
each rotor's thrust (the flight software does not know it), and the simulator advances one
period. Nothing of the detector's decision feeds back: the nominal law flies on, so the
detector's decision and latency can be read for any fault without the mode switch.

Disturbances (``Disturbance``): each rotor's thrust is multiplied by (1 + n_i(t) + n_c(t)),
n_i and n_c Ornstein-Uhlenbeck processes (gust-like thrust fluctuations: ``thrust_sigma`` of
each rotor alone, which torques the body, ``common_sigma`` of all together, a vertical gust;
correlation time ``correlation_s``), plus optional steps (``steps``: (t_s, rotor 1..4,
relative change of its speed, duration_s)), e.g. a short torque spike.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
import math
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from birotor_control.failure_detector import (
    DetectorStatus,
    FailureDetector,
    FailureDetectorConfig,
)
from birotor_control.frames import (
    paper_reference_from_rep103,
    paper_state_from_rep103,
    yaw_paper_from_odom,
)
from birotor_control.nominal_law import NominalController
from birotor_control.params import ModelParams, NominalGains
from birotor_node_kit.shared_parameters import GyroscopicModel
from birotor_planner.landing import LandingLimits
from birotor_planner.mission import nominal_mission
from birotor_planner.trajectory import Trajectory
from birotor_sim.simulator import (
    InitialState,
    MotorFault,
    NoiseConfig,
    SimConfig,
    Simulator,
    State,
)
from birotor_sim.vehicle import VehicleParams

CONTROL_PERIOD_S = 0.01
NO_NOISE = NoiseConfig()
#: corrupt(t_s, measurement, command) of fly(): what the detector sees instead, (t_s, q, w, v,
#: command), or 'skip' (no sample), or None (the sample as measured).
Corruption = Callable[[float, State, np.ndarray], tuple | Literal['skip'] | None]


def hovering_simulator(vehicle: VehicleParams, position_m: ArrayLike,
                       noise: NoiseConfig = NO_NOISE, seed: int = 0,
                       gyroscopic_model: GyroscopicModel | str = GyroscopicModel.CONSISTENT
                       ) -> Simulator:
    """The simulator of ``vehicle`` in the air (no ground) at position_m (m, odom), its four
    rotors at the hover speed: the start of every closed loop here."""
    hover = vehicle.hover_rotor_speed_rad_s(4)
    return Simulator(vehicle, SimConfig(noise=noise, seed=seed, ground_enabled=False,
                                        gyroscopic_model=GyroscopicModel(gyroscopic_model)),
                     InitialState(position_m=tuple(position_m), rotor_speeds_rad_s=(hover,) * 4))


@dataclass(frozen=True)
class Disturbance:
    """Rotor-thrust disturbances unknown to the flight software (see the module docstring)."""

    thrust_sigma: float = 0.0  # 1 sigma relative thrust fluctuation of each rotor alone
    common_sigma: float = 0.0  # 1 sigma relative fluctuation of all rotors together
    correlation_s: float = 0.2  # s
    steps: tuple[tuple[float, int, float, float], ...] = ()

    def speed_factors(self, rng: np.random.Generator, state: np.ndarray, t_s: float,
                      dt_s: float) -> np.ndarray:
        """Advance the OU states (in place, (5,): 4 rotors, common) and return the speed
        factors (4,)."""
        if self.thrust_sigma > 0.0 or self.common_sigma > 0.0:
            a = math.exp(-dt_s / self.correlation_s)
            state *= a
            sigmas = np.array([self.thrust_sigma] * 4 + [self.common_sigma])
            state += sigmas * math.sqrt(1.0 - a * a) * rng.standard_normal(5)
        thrust = 1.0 + state[:4] + state[4]
        for start, rotor, change, duration in self.steps:
            if start <= t_s < start + duration:
                thrust[rotor - 1] *= (1.0 + change) ** 2
        return np.sqrt(np.maximum(thrust, 0.0))


@dataclass
class LoopResult:
    """One run: the detector's statuses and the flown states (truth), one per period."""

    time_s: np.ndarray
    position_m: np.ndarray
    tilt_rad: np.ndarray
    statuses: list[DetectorStatus]
    decision: DetectorStatus | None  # the first latched status, or None
    max_speed_mps: float = 0.0
    extra: dict = field(default_factory=dict)

    @property
    def decision_time_s(self) -> float:
        """Sim time of the detector's decision, s (NaN without one)."""
        return self.decision.time_s if self.decision is not None else math.nan


def mismatched_vehicle(rng: np.random.Generator, mass_rel: float = 0.1,
                       inertia_rel: float = 0.2) -> VehicleParams:
    """The Pelican with mass and each inertia drawn uniformly within +-rel (a rigid body)."""
    base = VehicleParams()
    while True:
        inertia = tuple(float(v * (1.0 + rng.uniform(-inertia_rel, inertia_rel)))
                        for v in base.inertia_kg_m2)
        ix, iy, iz = inertia
        if ix + iy >= iz and iy + iz >= ix and ix + iz >= iy:
            break
    mass = base.mass_kg * (1.0 + rng.uniform(-mass_rel, mass_rel))
    return VehicleParams(mass_kg=mass, inertia_kg_m2=inertia)


def detector_config(noise: NoiseConfig, vehicle: VehicleParams | None = None,
                    **overrides) -> FailureDetectorConfig:
    """The detector for the nominal model and the given odometry noise (its design model)."""
    v = VehicleParams() if vehicle is None else vehicle
    model = ModelParams(mass_kg=v.mass_kg, inertia_kg_m2=v.inertia_kg_m2,
                        arm_length_m=v.arm_length_m, thrust_coefficient=v.thrust_coefficient,
                        drag_torque_coefficient=v.drag_torque_coefficient,
                        rotor_inertia_kg_m2=v.rotor_inertia_kg_m2,
                        max_rotor_speed_rad_s=v.max_rotor_speed_rad_s,
                        gravity_mps2=v.gravity_mps2)
    values = dict(rate_noise_sigma_rad_s=math.sqrt(noise.angular_velocity_variance_rad2_s2),
                  velocity_noise_sigma_mps=math.sqrt(noise.velocity_variance_m2_s2),
                  friction_n_m_s=v.friction_coefficients, model=model,
                  gyroscopic_model='consistent')
    values.update(overrides)
    return FailureDetectorConfig(**values)


def fly(trajectory: Trajectory, duration_s: float, *, noise: NoiseConfig = NO_NOISE, seed: int = 0,
        fault: MotorFault | None = None, vehicle: VehicleParams | None = None,
        detector: FailureDetectorConfig | None = None,
        disturbance: Disturbance | None = None, stop_at_decision: bool = True,
        stop_after_s: float = 0.05, corrupt: Corruption | None = None,
        gyroscopic_model: str = 'consistent') -> LoopResult:
    """
    Fly ``trajectory`` (odom) with the nominal law for duration_s, the detector watching.

    vehicle: the simulated vehicle (None: the nominal Pelican, which is also the model of the
    law and the detector). fault: a motor fault of the simulator. stop_at_decision: end
    stop_after_s after the first latched decision. corrupt(t_s, measurement, command) returns
    what the detector sees instead, (t_s, q, w, v, command), or 'skip' (no sample: a gap), or
    None (the sample as measured).
    """
    truth_vehicle = VehicleParams() if vehicle is None else vehicle
    disturbance = Disturbance() if disturbance is None else disturbance
    design = VehicleParams()
    model = ModelParams(mass_kg=design.mass_kg, inertia_kg_m2=design.inertia_kg_m2)
    law = NominalController(model, NominalGains())
    start = trajectory.sample(0.0).position
    sim = hovering_simulator(truth_vehicle, start, noise, seed, gyroscopic_model)
    hover = truth_vehicle.hover_rotor_speed_rad_s(4)
    if fault is not None:
        sim.add_fault(fault)
    det = FailureDetector(detector if detector is not None else detector_config(noise))
    rng = np.random.default_rng(seed + 1_000_003)
    ou = np.zeros(5)
    command = np.full(4, hover)
    n_steps = int(round(duration_s / CONTROL_PERIOD_S))
    times, positions, tilts, statuses = [], [], [], []
    decision = None
    max_speed = 0.0
    for k in range(n_steps):
        t = k * CONTROL_PERIOD_S
        meas = sim.measure()
        seen = (t, meas.orientation_wxyz, meas.angular_velocity_rad_s, meas.velocity_mps,
                command if k > 0 else None)
        status = None
        if corrupt is not None:
            altered = corrupt(t, meas, command)
            if altered is not None:
                seen = altered
        if seen != 'skip':
            status = det.update(*seen)
            statuses.append(status)
        if decision is None and status is not None and status.new_decision:
            decision = status
        truth = sim.truth()
        times.append(t)
        positions.append(truth.position_m)
        r33 = truth.rotation_matrix()[2, 2]
        tilts.append(math.acos(max(-1.0, min(1.0, r33))))
        max_speed = max(max_speed, float(np.linalg.norm(truth.velocity_mps)))
        if decision is not None and stop_at_decision and t >= decision.time_s + stop_after_s:
            break
        point = trajectory.sample(t)
        state = paper_state_from_rep103(meas.position_m, meas.velocity_mps,
                                        meas.orientation_wxyz, meas.angular_velocity_rad_s)
        reference = paper_reference_from_rep103(point.position, point.velocity,
                                                point.acceleration, point.jerk)
        out = law.update(state, reference, yaw_paper_from_odom(0.0))
        command = np.asarray(out.rotor_speeds_rad_s, dtype=float)
        factors = disturbance.speed_factors(rng, ou, t, CONTROL_PERIOD_S)
        applied = np.minimum(command * factors, truth_vehicle.max_rotor_speed_rad_s)
        sim.set_rotor_command(applied)
        sim.advance(CONTROL_PERIOD_S)
        if float(np.linalg.norm(truth.position_m - point.position)) > 5.0:
            break
    return LoopResult(time_s=np.array(times), position_m=np.array(positions),
                      tilt_rad=np.array(tilts), statuses=statuses, decision=decision,
                      max_speed_mps=max_speed)


def hover(position: ArrayLike = (0.0, 0.0, 1.5), duration_s: float = 10.0) -> Trajectory:
    """A hover reference."""
    return nominal_mission(np.asarray(position, dtype=float), dwell_s=duration_s)


def forward_flight(speed_mps: float = 1.0) -> Trajectory:
    """A long straight leg (8 m) flown at up to speed_mps: the fault lands mid-leg."""
    limits = LandingLimits(max_speed_mps=speed_mps, max_acceleration_mps2=1.5)
    return nominal_mission([[0.0, 0.0, 1.5], [8.0, 0.0, 1.5]], limits=limits, dwell_s=0.5)


def fastest_legs(rng: np.random.Generator, n_legs: int = 8, max_speed_mps: float = 2.0,
                 max_acceleration_mps2: float = 3.0, extent_m: float = 3.0) -> Trajectory:
    """Random waypoints flown rest-to-rest at the shortest durations the limits allow."""
    points = [np.array([0.0, 0.0, 2.0])]
    for _ in range(n_legs):
        points.append(np.array([rng.uniform(-extent_m, extent_m),
                                rng.uniform(-extent_m, extent_m),
                                rng.uniform(1.0, 1.0 + extent_m)]))
    limits = LandingLimits(max_speed_mps=max_speed_mps,
                           max_acceleration_mps2=max_acceleration_mps2)
    return nominal_mission(np.array(points), limits=limits, dwell_s=0.0,
                           min_segment_duration_s=0.5)
