"""
Closed-loop runs of the flight-control core with the simulator and planner cores (no ROS).

One loop for the tests and for benchmark/cases_table.py. Every control period (10 ms): the
simulator's measurement (odom/FLU) is converted once (frames.py), the active law computes the
rotor speeds, they are applied after ``latency_steps`` control periods, and the simulator
advances one period. Modes: with ``fault_onset_s`` None the birotor law runs from t = 0 (the
paper's case studies: "the controller has been already switched"); otherwise the nominal law
flies ``trajectory`` until the failure is detected one control period after its onset, then
the birotor law lands on a plan from the measured state (birotor_planner.landing).
"""

from collections import deque
from dataclasses import dataclass, field
import math
import time

import numpy as np

from birotor_control.birotor_law import BirotorController, ControlledAxis
from birotor_control.frames import (
    paper_reference_from_rep103,
    paper_state_from_rep103,
    yaw_paper_from_odom,
)
from birotor_control.nominal_law import NominalController
from birotor_control.params import BirotorGains, ModelParams, NominalGains
from birotor_planner.landing import LandingLimits, plan_emergency_landing
from birotor_sim.simulator import InitialState, MotorFault, SimConfig, Simulator
from birotor_sim.vehicle import VehicleParams

CONTROL_PERIOD_S = 0.01
# Position error beyond which a run is declared diverged (the landings span ~1.7 m).
DIVERGENCE_ERROR_M = 5.0


@dataclass
class CaseMetrics:
    """Summary of one run (errors in m, angles in rad, times in s)."""

    rms_error_trajectory_m: float
    max_error_trajectory_m: float
    rms_error_hold_m: float
    max_error_hold_m: float
    final_error_m: float
    max_uncontrolled_angle_rad: float
    saturation_fraction: float
    compute_mean_s: float
    compute_p99_s: float
    diverged: bool
    divergence_time_s: float
    divergence_reason: str


@dataclass
class RunResult:
    """Time histories of a run (truth, odom/FLU unless said), one row per control period."""

    time_s: np.ndarray
    position_m: np.ndarray
    reference_m: np.ndarray
    error_m: np.ndarray
    rpy_rad: np.ndarray
    body_rates_flu_rad_s: np.ndarray
    rotor_command_rad_s: np.ndarray
    saturated: np.ndarray
    compute_time_s: np.ndarray
    birotor_active: np.ndarray
    angle_error_rad: np.ndarray
    alpha_mps2: np.ndarray
    lyapunov_derivative: np.ndarray
    controlled_axis: ControlledAxis | None
    switch_time_s: float
    trajectory_end_s: float
    landing_point_m: np.ndarray
    touchdown: object = None
    diverged: bool = False
    divergence_time_s: float = math.nan
    divergence_reason: str = ''
    landing_duration_s: float = math.nan
    extra: dict = field(default_factory=dict)

    def metrics(self) -> CaseMetrics:
        """Errors during the trajectory [switch, end of motion] and the final hold."""
        t = self.time_s
        traj = (t >= self.switch_time_s) & (t <= self.trajectory_end_s)
        hold = t > self.trajectory_end_s

        def rms(mask):
            return float(np.sqrt(np.mean(self.error_m[mask] ** 2))) if np.any(mask) else math.nan

        def peak(mask):
            return float(np.max(self.error_m[mask])) if np.any(mask) else math.nan

        if self.touchdown is not None:
            final = float(np.linalg.norm(np.asarray(self.touchdown.position_m)[:2]
                                         - self.landing_point_m[:2]))
        else:
            final = float(np.linalg.norm(self.position_m[-1] - self.landing_point_m))
        active = self.birotor_active
        if self.controlled_axis is ControlledAxis.ROLL:
            uncontrolled = np.abs(self.rpy_rad[active, 1])
        else:
            uncontrolled = np.abs(self.rpy_rad[active, 0])
        sat = np.any(self.saturated[active], axis=1) if np.any(active) else np.zeros(0)
        ct = self.compute_time_s[active]
        return CaseMetrics(
            rms_error_trajectory_m=rms(traj), max_error_trajectory_m=peak(traj),
            rms_error_hold_m=rms(hold), max_error_hold_m=peak(hold), final_error_m=final,
            max_uncontrolled_angle_rad=float(np.max(uncontrolled)) if uncontrolled.size
            else math.nan,
            saturation_fraction=float(np.mean(sat)) if sat.size else math.nan,
            compute_mean_s=float(np.mean(ct)) if ct.size else math.nan,
            compute_p99_s=float(np.percentile(ct, 99)) if ct.size else math.nan,
            diverged=self.diverged, divergence_time_s=self.divergence_time_s,
            divergence_reason=self.divergence_reason)


def birotor_hover_speeds(vehicle: VehicleParams, failed_motor: int) -> tuple[float, ...]:
    """Rotor speeds of a level birotor hover (the pair opposite the failed one off)."""
    w = vehicle.hover_rotor_speed_rad_s(2)
    return (0.0, w, 0.0, w) if failed_motor in (1, 3) else (w, 0.0, w, 0.0)


def run(sim_config: SimConfig, initial_state: InitialState, trajectory, failed_motor: int | None,
        duration_s: float, fault_onset_s: float | None = None, latency_steps: int = 0,
        vehicle: VehicleParams | None = None, gains: BirotorGains | None = None,
        nominal_gains: NominalGains | None = None, landing_limits: LandingLimits | None = None,
        landing_point=(0.0, 0.0, 0.0), stop_at_touchdown: bool = True,
        landing_duration_s: float | None = None, yaw_ref_odom_rad: float = 0.0,
        emergency_law=BirotorController) -> RunResult:
    """
    Fly one case; see the module docstring.

    trajectory: the birotor reference from t = 0 (fault_onset_s None) or the nominal one
    (odom), flown by the nominal law with yaw_ref_odom_rad. failed_motor: 1..4, or None for a
    nominal-only flight. latency_steps: command
    delay in control periods (0: applied right after the measurement, as in the paper).
    emergency_law: (model, gains, failed_motor) -> the birotor law; the paper's by default,
    momentum_law.emergency_controller_factory(...) for the LQR.
    Stops at a touchdown (stop_at_touchdown), at duration_s, or on divergence (the law
    refusing the state, |error| > DIVERGENCE_ERROR_M, non-finite values).
    """
    vehicle = VehicleParams() if vehicle is None else vehicle
    model = ModelParams.from_mapping({f: getattr(vehicle, f) for f in
                                      vehicle.__dataclass_fields__})
    gains = BirotorGains() if gains is None else gains
    nominal_gains = NominalGains() if nominal_gains is None else nominal_gains
    landing_limits = LandingLimits() if landing_limits is None else landing_limits
    sim = Simulator(vehicle, sim_config, initial_state)
    birotor = None
    nominal = NominalController(model, nominal_gains)
    reference_traj = trajectory
    ref_t0 = 0.0
    switch_time = math.inf
    landing_duration = math.nan
    if failed_motor is not None and fault_onset_s is None:
        sim.add_fault(MotorFault(motor=failed_motor, effectiveness=0.0, onset_time_s=0.0))
        birotor = emergency_law(model, gains, failed_motor)
        switch_time = 0.0
    elif failed_motor is not None:
        sim.add_fault(MotorFault(motor=failed_motor, effectiveness=0.0,
                                 onset_time_s=fault_onset_s))
    detect_time = math.inf if fault_onset_s is None else fault_onset_s + CONTROL_PERIOD_S
    n_steps = int(round(duration_s / CONTROL_PERIOD_S))
    rows = {k: [] for k in ('t', 'p', 'ref', 'rpy', 'w', 'cmd', 'sat', 'ct', 'bi', 'ea', 'al',
                            'lv')}
    queue: deque = deque([np.asarray(initial_state.rotor_speeds_rad_s, float)] * latency_steps)
    diverged, div_time, div_reason = False, math.nan, ''
    traj_end = trajectory.duration_s
    for k in range(n_steps):
        t = k * CONTROL_PERIOD_S
        if birotor is None and failed_motor is not None and t >= detect_time - 1e-9:
            meas = sim.measure()
            birotor = emergency_law(model, gains, failed_motor)
            plan = plan_emergency_landing(meas.position_m, meas.velocity_mps,
                                          landing_point=landing_point, limits=landing_limits,
                                          duration_s=landing_duration_s)
            reference_traj, ref_t0, switch_time = plan.trajectory, t, t
            landing_duration = plan.duration_s
            traj_end = t + plan.duration_s
        meas = sim.measure()
        truth = sim.truth()
        point = reference_traj.sample(t - ref_t0)
        start = time.perf_counter()
        try:
            state = paper_state_from_rep103(meas.position_m, meas.velocity_mps,
                                            meas.orientation_wxyz, meas.angular_velocity_rad_s)
            reference = paper_reference_from_rep103(point.position, point.velocity,
                                                    point.acceleration, point.jerk)
            if birotor is not None:
                out = birotor.update(state, reference)
                speeds, sat = out.rotor_speeds_rad_s, out.saturated
                extra = (out.angle_error_rad, out.alpha_mps2, out.lyapunov_derivative)
            else:
                out = nominal.update(state, reference, yaw_paper_from_odom(yaw_ref_odom_rad))
                speeds, sat = out.rotor_speeds_rad_s, out.saturated
                extra = (math.nan, math.nan, math.nan)
        except ValueError as error:
            diverged, div_time, div_reason = True, t, f'law refused the state: {error}'
            break
        elapsed = time.perf_counter() - start
        error_norm = float(np.linalg.norm(truth.position_m - point.position))
        rows['t'].append(t)
        rows['p'].append(truth.position_m)
        rows['ref'].append(point.position)
        rows['rpy'].append(truth.euler_rpy_rad())
        rows['w'].append(truth.angular_velocity_rad_s)
        rows['cmd'].append(speeds)
        rows['sat'].append(sat)
        rows['ct'].append(elapsed)
        rows['bi'].append(birotor is not None)
        rows['ea'].append(extra[0])
        rows['al'].append(extra[1])
        rows['lv'].append(extra[2])
        if not math.isfinite(error_norm) or error_norm > DIVERGENCE_ERROR_M:
            diverged, div_time = True, t
            div_reason = f'position error {error_norm:.3g} m > {DIVERGENCE_ERROR_M} m'
            break
        queue.append(np.asarray(speeds, dtype=float))
        sim.set_rotor_command(queue.popleft())
        sim.advance(CONTROL_PERIOD_S)
        if stop_at_touchdown and sim.touchdown is not None:
            break
    arrays = {k: np.array(v) for k, v in rows.items()}
    error = np.linalg.norm(arrays['p'] - arrays['ref'], axis=1) if len(rows['t']) else \
        np.zeros(0)
    return RunResult(
        time_s=arrays['t'], position_m=arrays['p'], reference_m=arrays['ref'], error_m=error,
        rpy_rad=arrays['rpy'], body_rates_flu_rad_s=arrays['w'],
        rotor_command_rad_s=arrays['cmd'], saturated=arrays['sat'].astype(bool),
        compute_time_s=arrays['ct'], birotor_active=arrays['bi'].astype(bool),
        angle_error_rad=arrays['ea'], alpha_mps2=arrays['al'],
        lyapunov_derivative=arrays['lv'],
        controlled_axis=None if birotor is None else birotor.controlled_axis,
        switch_time_s=switch_time, trajectory_end_s=traj_end,
        landing_point_m=np.asarray(landing_point, dtype=float), touchdown=sim.touchdown,
        diverged=diverged, divergence_time_s=div_time, divergence_reason=div_reason,
        landing_duration_s=landing_duration)


@dataclass(frozen=True)
class PaperCase:
    """One of the paper's case studies (Sec. IV-B) on one gyroscopic setting."""

    name: str
    sim_config: SimConfig
    initial_state: InitialState
    trajectory: object
    duration_s: float
    failed_motor: int = 2


def paper_case(name: str, gyroscopic_model: str = 'paper', seed: int = 1,
               failed_motor: int = 2) -> PaperCase:
    """
    Case A, B or C as the paper runs them: already in emergency mode (2, 4 off), no ground
    (the paper's origin is a point in the air), initial yaw rate 3 rad/s about z_FRD (about
    -z_FLU; the sign follows the failed pair's spin), the paper's steady-state hold appended.
    B: the paper's noise variances (seeded) and 4 deg initial roll and pitch.
    """
    from birotor_planner.cases import (
        CASE_A_STEADY_STATE_S,
        CASE_C_P1,
        CASE_C_STEADY_STATE_S,
        case_a_trajectory,
        case_c_trajectory,
    )
    from birotor_sim.simulator import GyroscopicModel, NoiseConfig

    noise = NoiseConfig.paper_case_b() if name == 'B' else NoiseConfig()
    config = SimConfig(gyroscopic_model=GyroscopicModel(gyroscopic_model), noise=noise,
                       seed=seed, ground_enabled=False)
    spin_flu = -3.0 if failed_motor in (2, 4) else 3.0
    tilt = math.radians(4.0) if name == 'B' else 0.0
    speeds = birotor_hover_speeds(VehicleParams(), failed_motor)
    if name in ('A', 'B'):
        trajectory = case_a_trajectory()
        start = (1.0, 1.0, 1.0)
        duration = trajectory.duration_s + CASE_A_STEADY_STATE_S
    elif name == 'C':
        trajectory = case_c_trajectory()
        start = CASE_C_P1
        duration = trajectory.duration_s + CASE_C_STEADY_STATE_S
    else:
        raise ValueError(f'case must be A, B or C, got {name!r}')
    initial = InitialState(position_m=start, roll_rad=tilt, pitch_rad=tilt,
                           angular_velocity_rad_s=(0.0, 0.0, spin_flu), rotor_speeds_rad_s=speeds)
    return PaperCase(name, config, initial, trajectory, duration, failed_motor)


def run_paper_case(case: PaperCase, **kwargs) -> RunResult:
    """run() on a PaperCase."""
    return run(case.sim_config, case.initial_state, case.trajectory, case.failed_motor,
               case.duration_s, **kwargs)


@dataclass(frozen=True)
class LateDetectionCase:
    """
    A propeller lost in flight and announced late, flown by the flight software's cores.

    start: 'hover' (at height_m) or 'forward' (forward_speed_mps along +x at height_m: the
    mission is a straight leg at that speed, the fault mid-leg). latency_s: onset -> detection.
    motor_lag_s: the simulator's motor_time_constant_s. recovery: the RECOVERY phase on.
    """

    latency_s: float = 0.05
    start: str = 'hover'
    height_m: float = 1.5
    forward_speed_mps: float = 1.0
    motor: int = 2
    motor_lag_s: float = 0.0
    recovery: bool = True
    onset_s: float = 3.0
    duration_s: float = 20.0


def run_late_detection(case: LateDetectionCase, lqr=None, nominal_gains=None,
                       stop_on_touchdown: bool = True) -> dict:
    """
    Fly a LateDetectionCase with the real cores in the graph's order: every control period the
    mode manager steps on the measured odometry, the planner's schedule answers the mode
    (hold at RECOVERY, plan at EMERGENCY_LANDING, both from that odometry), the supervisor
    computes the command from the same odometry and the simulator advances one period.
    (The graph's lookahead only shifts when a decision is made, not what it is made on.)
    Returns the run's numbers: landed, landing_error_m, touchdown_speed_mps, max_tilt_deg,
    altitude_lost_m, time_to_recover_s (switch -> landing planned), modes [(t, name)].
    """
    from birotor_control.mode_manager import (
        FlightModeId,
        ModeManager,
        ModeManagerConfig,
        OdometrySample,
        ScheduledFault,
    )
    from birotor_control.momentum_law import emergency_controller_factory
    from birotor_control.supervisor import FlightControlSupervisor, LawId, ModeInput
    from birotor_planner.mission import nominal_mission
    from birotor_planner.schedule import ReferenceSchedule
    from birotor_sim.simulator import GyroscopicModel

    vehicle = VehicleParams()
    model = ModelParams.from_mapping({f: getattr(vehicle, f) for f in
                                      vehicle.__dataclass_fields__})
    limits = LandingLimits(max_speed_mps=0.5, max_acceleration_mps2=0.5)
    h, v = case.height_m, case.forward_speed_mps
    if case.start == 'hover':
        start = (0.0, 0.0, h)
        mission = nominal_mission(np.array(start))
        velocity = (0.0, 0.0, 0.0)
        landing_point = (0.0, 0.0, 0.0)
    elif case.start == 'forward':
        from birotor_planner.trajectory import Trajectory

        class Line(Trajectory):
            """Straight flight at v along +x from (-v onset, 0, h)."""

            duration_s = 1e6
            start_position = np.array([-v * case.onset_s, 0.0, h])
            end_position = start_position

            def _evaluate(self, times_s):
                out = np.zeros((5, times_s.shape[0], 3))
                out[0, :, 0] = -v * case.onset_s + v * times_s
                out[0, :, 2] = h
                out[1, :, 0] = v
                return out

        mission = Line()
        start = tuple(Line.start_position)
        velocity = (v, 0.0, 0.0)
        landing_point = (0.0, 0.0, 0.0)
    else:
        raise ValueError(f'start must be hover or forward, got {case.start!r}')
    schedule = ReferenceSchedule(mission, limits, landing_point)
    manager = ModeManager(ModeManagerConfig(
        detection_latency_s=case.latency_s, recovery_enabled=case.recovery,
        scheduled_faults=(ScheduledFault(case.motor, 0.0, case.onset_s),)))
    # The motor lag is part of the design: both laws are told the simulator's time constant.
    from birotor_control.momentum_law import LqrWeights
    lag = case.motor_lag_s
    supervisor = FlightControlSupervisor(
        model, BirotorGains(), nominal_gains or NominalGains(motor_time_constant_s=lag),
        LawId.BIROTOR_LQR, emergency_controller_factory(
            'momentum_lqr', lqr or LqrWeights(motor_time_constant_s=lag)))
    w = vehicle.hover_rotor_speed_rad_s(4)
    sim = Simulator(vehicle, SimConfig(gyroscopic_model=GyroscopicModel.CONSISTENT,
                                       motor_time_constant_s=case.motor_lag_s),
                    InitialState(position_m=start, velocity_mps=velocity,
                                 rotor_speeds_rad_s=(w,) * 4))
    modes, max_tilt, min_z, switch_z = [], 0.0, math.inf, math.nan
    switch_t = plan_t = math.nan
    plan_state = None
    hold = switch_position = landing_start = None
    recovery_reason = ''
    last_mode = None
    for k in range(int(round(case.duration_s / CONTROL_PERIOD_S))):
        t = k * CONTROL_PERIOD_S
        meas = sim.measure()
        sample = OdometrySample(t, tuple(meas.position_m), tuple(meas.velocity_mps),
                                tuple(meas.orientation_wxyz),
                                tuple(meas.angular_velocity_rad_s))
        status = manager.step(t, sample, touchdown_reported=sim.touchdown is not None)
        for fault in status.faults_to_inject:
            sim.add_fault(MotorFault(fault.motor, fault.effectiveness, fault.onset_time_s))
        if status.hold_request:
            schedule.hold_recovery(t, meas.position_m)
            hold = schedule.trajectory.sample(0.0).position
        if status.plan_request:
            schedule.plan_landing(t, meas.position_m, meas.velocity_mps)
            plan_t, plan_state = t, sample
            landing_start = schedule.trajectory.sample(0.0).position
            if last_mode == FlightModeId.RECOVERY:
                recovery_reason = status.reason.name
        if status.mode != last_mode:
            modes.append((round(t, 3), status.mode.name))
            if status.mode == FlightModeId.FAILURE_DETECTED:
                switch_t, switch_z = t, float(meas.position_m[2])
                switch_position = np.array(meas.position_m)
            last_mode = status.mode
        point = schedule.sample(t).point
        state = paper_state_from_rep103(meas.position_m, meas.velocity_mps,
                                        meas.orientation_wxyz, meas.angular_velocity_rad_s)
        reference = paper_reference_from_rep103(point.position, point.velocity,
                                                point.acceleration, point.jerk)
        result = supervisor.step(t, state, reference, 0.0, ModeInput(
            status.mode, status.failed_motor, status.motors_off))
        truth = sim.truth()
        R = truth.rotation_matrix()
        if t >= case.onset_s:
            max_tilt = max(max_tilt, math.degrees(math.acos(max(-1.0, min(1.0, R[2, 2])))))
            if math.isnan(plan_t) or t <= plan_t:
                min_z = min(min_z, float(truth.position_m[2]))
        sim.set_rotor_command(result.rotor_speeds_rad_s)
        sim.advance(CONTROL_PERIOD_S)
        if stop_on_touchdown and sim.touchdown is not None:
            break
        if status.mode == FlightModeId.DISARMED and t > manager.history[-1].time_s + 2.0:
            break  # disarmed above the ground (touchdown seen in the state) and no contact
    td = sim.touchdown
    error = (math.nan if td is None else
             float(np.linalg.norm(np.asarray(td.position_m)[:2] - np.asarray(landing_point)[:2])))
    return dict(
        landed=td is not None, landing_error_m=error,
        touchdown_speed_mps=math.nan if td is None else math.hypot(
            td.vertical_speed_mps, td.horizontal_speed_mps),
        max_tilt_deg=max_tilt, altitude_lost_m=switch_z - min_z,
        time_to_recover_s=plan_t - switch_t, modes=modes, plan_state=plan_state,
        switch_time_s=switch_t, plan_time_s=plan_t, touchdown=td, hold_m=hold,
        switch_position_m=switch_position, landing_start_m=landing_start,
        recovery_reason=recovery_reason)
