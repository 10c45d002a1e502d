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
