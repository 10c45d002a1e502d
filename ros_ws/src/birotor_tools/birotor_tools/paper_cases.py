"""Closed-loop cases flown by the in-process engine: the paper's case studies and friends.

Scenario mappings built in code (birotor_tools.scenario.build_scenario) for the tests and the
benchmarks (ros_ws/tools/cases_table.py, compare_laws.py), flown by
birotor_tools.engine.run_scenario with the flight software's own cores, and the error
histories and metrics they look at:

* ``paper_case``: case A, B or C as the paper runs them (Sec. IV-B): already in emergency
  mode (motor 2 failed, 2 and 4 off), no ground (the paper's origin is a point in the air),
  initial yaw rate 3 rad/s about z_FRD (-z_FLU for the 2-4 pair; the sign follows the failed
  pair's spin), the case trajectory, then its end point held for the paper's steady state.
  B: the paper's noise variances (seeded) and 4 deg initial roll and pitch.
* ``hover_failure``: a four-rotor flight at a hover point, a motor lost at fault_onset_s,
  detected one control period later, the landing planned from the state of the switch.
* ``nominal_hover``: the nominal law settling on a hover point (no fault).

``fly(scenario)`` returns a ``CaseRun``: one row per control step (ground truth, odom/FLU),
the position error against the setpoint of the step, and ``metrics()``. A run has diverged
where the law first refused the state, or where the error passed DIVERGENCE_ERROR_M or
stopped being finite; its rows end there (the engine flies on, the analysis does not).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math
from pathlib import Path

import numpy as np

from birotor_control.birotor_law import ControlledAxis
from birotor_control.params import EmergencyLaw
from birotor_control.supervisor import LawId
from birotor_planner.cases import (
    CASE_A_STEADY_STATE_S,
    CASE_C_P1,
    CASE_C_STEADY_STATE_S,
    case_a_trajectory,
    case_c_trajectory,
)
from birotor_planner.schedule import Phase
from birotor_sim.vehicle import VehicleParams
from birotor_tools.engine import EngineRun, run_scenario
from birotor_tools.scenario import Scenario, build_scenario, repo_root

CONTROL_PERIOD_S = 0.01
#: A point or vector of three values (a list, a tuple or an array).
Vector3 = Sequence[float] | np.ndarray
# Position error beyond which a run is declared diverged (the landings span ~1.7 m).
DIVERGENCE_ERROR_M = 5.0
# Laws in ControllerState.law that are birotor laws.
_BIROTOR_LAWS = (int(LawId.BIROTOR_PAPER), int(LawId.BIROTOR_LQR))
_PHASE_EMERGENCY_LANDING = int(Phase.EMERGENCY_LANDING)
# The paper's cases have no ground: the mode manager sees their end point (z = 0) as a
# touchdown; LANDED keeps the birotor law flying, and the disarm waits past the run.
_NEVER_DISARM = {'disarm_delay_s': 60.0}


def _controller(law: EmergencyLaw | str, lqr_design: str | None,
                vehicle: VehicleParams) -> dict:
    """The scenario's controller section: the paper's law, or the LQR designed for the
    gyroscopic setting lqr_design (its design model's friction from the vehicle)."""
    if EmergencyLaw(law) is EmergencyLaw.PAPER:
        return {'emergency_law': EmergencyLaw.PAPER.value}
    friction = vehicle.friction_coefficients
    return {'emergency_law': EmergencyLaw.MOMENTUM.value, 'momentum': {
        'gyroscopic_setting': lqr_design, 'yaw_friction_n_m_s': float(friction[2]),
        'tilt_friction_n_m_s': [float(friction[0]), float(friction[1])]}}


def paper_case(name: str, gyroscopic_model: str = 'paper', seed: int = 1,
               failed_motor: int = 2, law: str = 'paper', lqr_design: str | None = None,
               latency_steps: int = 0) -> Scenario:
    """Case A, B or C (module docstring) on a gyroscopic setting, flown by law ('paper' or
    'momentum', the LQR designed for lqr_design, by default the setting flown);
    latency_steps delays every command by that many control periods."""
    vehicle = VehicleParams()
    if name in ('A', 'B'):
        start, duration = (1.0, 1.0, 1.0), case_a_trajectory().duration_s + \
            CASE_A_STEADY_STATE_S
    elif name == 'C':
        start, duration = CASE_C_P1, case_c_trajectory().duration_s + CASE_C_STEADY_STATE_S
    else:
        raise ValueError(f'case must be A, B or C, got {name!r}')
    tilt = math.radians(4.0) if name == 'B' else 0.0
    data = {
        'name': f'paper_case_{name.lower()}_{gyroscopic_model}', 'duration_s': duration,
        'seed': seed,
        'physics': {'gyroscopic_model': gyroscopic_model, 'ground_enabled': False,
                    'command_delay_periods': latency_steps},
        'noise': 'paper_case_b' if name == 'B' else 'none',
        'initial': {'position_m': list(start), 'roll_rad': tilt, 'pitch_rad': tilt,
                    'angular_velocity_rad_s': [0.0, 0.0,
                                               -3.0 if failed_motor in (2, 4) else 3.0],
                    'rotor_speeds_rad_s': 'hover'},
        'start_mode': 'emergency_landing', 'initial_failed_motor': failed_motor,
        'landing': {'point_m': [0.0, 0.0, 0.0], 'trajectory': f'case_{name.lower()}'},
        'controller': _controller(law, lqr_design or gyroscopic_model, vehicle),
        'mode_manager': dict(_NEVER_DISARM),
    }
    return build_scenario(data, Path(f'{data["name"]}.yaml'), repo_root())


def hover_failure(failed_motor: int, hover_m: Vector3, fault_onset_s: float,
                  duration_s: float, gyroscopic_model: str = 'paper', law: str = 'paper',
                  lqr_design: str | None = None, roll_rad: float = 0.0,
                  pitch_rad: float = 0.0,
                  angular_velocity_rad_s: Vector3 = (0.0, 0.0, 0.0)) -> Scenario:
    """A four-rotor hover at hover_m (odom) from the given attitude and body rates (FLU),
    failed_motor lost at fault_onset_s (detected one period later), landed at the origin
    on the plan from the state of the switch (ground on)."""
    vehicle = VehicleParams()
    data = {
        'name': f'hover_failure_motor{failed_motor}', 'duration_s': duration_s,
        'physics': {'gyroscopic_model': gyroscopic_model, 'ground_enabled': True},
        'initial': {'position_m': [float(v) for v in hover_m], 'roll_rad': roll_rad,
                    'pitch_rad': pitch_rad,
                    'angular_velocity_rad_s': [float(v) for v in angular_velocity_rad_s],
                    'rotor_speeds_rad_s': 'hover'},
        'mission': {'waypoints_m': [[float(v) for v in hover_m]]},
        'fault': {'motor': failed_motor, 'effectiveness': 0.0, 'onset_time_s': fault_onset_s,
                  'detection_latency_s': CONTROL_PERIOD_S},
        'landing': {'point_m': [0.0, 0.0, 0.0], 'trajectory': 'plan'},
        'controller': _controller(law, lqr_design or gyroscopic_model, vehicle),
    }
    return build_scenario(data, Path(f'{data["name"]}.yaml'), repo_root())


def nominal_hover(target_m: Vector3, initial_m: Vector3, duration_s: float,
                  roll_rad: float = 0.0, pitch_rad: float = 0.0, yaw_rad: float = 0.0,
                  angular_velocity_rad_s: Vector3 = (0.0, 0.0, 0.0),
                  yaw_reference_rad: float = 0.0,
                  ground_enabled: bool = False) -> Scenario:
    """The nominal law from initial_m and the given attitude to a hover at target_m (odom)
    with yaw_reference_rad (REP 103); no fault."""
    data = {
        'name': 'nominal_hover', 'duration_s': duration_s,
        'physics': {'ground_enabled': ground_enabled},
        'initial': {'position_m': [float(v) for v in initial_m], 'roll_rad': roll_rad,
                    'pitch_rad': pitch_rad, 'yaw_rad': yaw_rad,
                    'angular_velocity_rad_s': [float(v) for v in angular_velocity_rad_s],
                    'rotor_speeds_rad_s': 'hover'},
        'mission': {'waypoints_m': [[float(v) for v in target_m]],
                    'yaw_rad': yaw_reference_rad},
    }
    return build_scenario(data, Path('nominal_hover.yaml'), repo_root())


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
class CaseRun:
    """Time histories of a run, one row per control step up to its divergence (ground
    truth, odom/FLU unless said), and the engine's run."""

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
    touchdown: dict | None
    diverged: bool
    divergence_time_s: float
    divergence_reason: str
    engine: EngineRun

    def metrics(self) -> CaseMetrics:
        """Errors during the trajectory [switch, end of motion] and the final hold."""
        t = self.time_s
        traj = (t >= self.switch_time_s - 1e-9) & (t <= self.trajectory_end_s + 1e-9)
        hold = t > self.trajectory_end_s + 1e-9

        def rms(mask: np.ndarray) -> float:
            return float(np.sqrt(np.mean(self.error_m[mask] ** 2))) if np.any(mask) else math.nan

        def peak(mask: np.ndarray) -> float:
            return float(np.max(self.error_m[mask])) if np.any(mask) else math.nan

        if self.touchdown is not None:
            final = float(np.linalg.norm(np.asarray(self.touchdown['position'])[:2]
                                         - self.landing_point_m[:2]))
        elif self.position_m.size:
            final = float(np.linalg.norm(self.position_m[-1] - self.landing_point_m))
        else:
            final = math.nan
        active = self.birotor_active
        column = 1 if self.controlled_axis is ControlledAxis.ROLL else 0
        uncontrolled = np.abs(self.rpy_rad[active, column])
        sat = self.saturated[active]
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


def _rpy(quaternion_xyzw: np.ndarray) -> np.ndarray:
    """REP 103 (roll, pitch, yaw) of unit quaternions (x, y, z, w), (N, 4) -> (N, 3): the ZYX
    angles of their rotation matrices (birotor_sim.rotations), vectorised."""
    x, y, z, w = np.asarray(quaternion_xyzw, dtype=float).reshape(-1, 4).T
    roll = np.arctan2(2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y))
    pitch = -np.arcsin(np.clip(2.0 * (x * z - w * y), -1.0, 1.0))
    yaw = np.arctan2(2.0 * (x * y + w * z), 1.0 - 2.0 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=1)


def fly(scenario: Scenario) -> CaseRun:
    """Fly a scenario in-process and turn its run into a CaseRun (module docstring)."""
    engine = run_scenario(scenario, keep_run_data=True)
    data, trace = engine.run_data, engine.trace
    # One row per controller step, at the stamps of the published states (t_k).
    ctrl = data.controller
    t = ctrl['t']
    state_index = np.searchsorted(data.odom['t'], t - 1e-9)
    position = data.odom['position'][state_index]
    quaternion = data.odom['quaternion'][state_index]  # x, y, z, w
    setpoint_index = np.clip(np.searchsorted(data.setpoint['t'], t - 1e-9), 0,
                             len(data.setpoint['t']) - 1)
    reference = data.setpoint['position'][setpoint_index]
    error = np.linalg.norm(position - reference, axis=1)
    rpy = _rpy(quaternion)
    law = ctrl['law']
    active = np.isin(law, _BIROTOR_LAWS)
    # Divergence: the first refusal by the law, or the first error past the limit.
    refusal = trace['law_refusals'][0] if trace['law_refusals'] else None
    bad = np.flatnonzero(~np.isfinite(error) | (error > DIVERGENCE_ERROR_M))
    end, div_time, reason = len(t), math.nan, ''
    if refusal is not None:
        end = int(np.searchsorted(t, refusal[0] - 1e-9))
        div_time, reason = refusal[0], f'law refused the state: {refusal[1]}'
    if bad.size and bad[0] < end:
        end = int(bad[0]) + 1
        div_time = float(t[bad[0]])
        reason = f'position error {error[bad[0]]:.3g} m > {DIVERGENCE_ERROR_M} m'
    rows = slice(0, end)
    emergency = data.setpoint['phase'] == _PHASE_EMERGENCY_LANDING
    trajectory_end = float(data.setpoint['t'][emergency][-1]) if emergency.any() else (
        float(t[-1]) if len(t) else 0.0)
    switch = float(t[active][0]) if active.any() else math.inf
    axis = ctrl['controlled_axis'][active]
    controlled = None if not axis.size else (
        ControlledAxis.ROLL if axis[0] == 2 else ControlledAxis.PITCH)
    return CaseRun(
        time_s=t[rows], position_m=position[rows], reference_m=reference[rows],
        error_m=error[rows], rpy_rad=rpy[rows],
        body_rates_flu_rad_s=trace['angular_velocity_rad_s'][state_index][rows],
        rotor_command_rad_s=ctrl['rotor_speed_command'][rows],
        saturated=ctrl['any_saturated'][rows].astype(bool),
        compute_time_s=trace['compute_s'][rows], birotor_active=active[rows],
        angle_error_rad=ctrl['angle_error'][rows], alpha_mps2=ctrl['alpha'][rows],
        lyapunov_derivative=ctrl['lyapunov_derivative'][rows], controlled_axis=controlled,
        switch_time_s=switch, trajectory_end_s=trajectory_end,
        landing_point_m=np.asarray(scenario.landing_point_m, dtype=float),
        touchdown=data.touchdown, diverged=bool(refusal is not None or bad.size),
        divergence_time_s=div_time, divergence_reason=reason, engine=engine)
