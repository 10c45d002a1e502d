"""The planner node's parameter table and what it is built from (no ROS).

The node (planner_node.py) declares these parameters; the in-process engine resolves the same
table (birotor_node_kit.parameters.resolve_parameters) and builds the same PlannerCore.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from birotor_node_kit.parameters import (
    STAMP_PARAMETERS,
    ParameterError,
    ParameterSpec,
)
from birotor_node_kit.shared_parameters import LOOKAHEAD_PARAMETER
from birotor_planner.cases import case_a_trajectory, case_c_trajectory
from birotor_planner.landing import LandingLimits
from birotor_planner.mission import nominal_mission
from birotor_planner.trajectory import Trajectory

_LIMITS = LandingLimits()

PARAMETERS = (
    ParameterSpec('control_period_s', 0.01, 'control period', 's', 1e-3, 0.1),
    ParameterSpec('mission.waypoints', [0.0, 0.0, 1.5],
                  'nominal mission: waypoints x1, y1, z1, x2, ... in odom (one = hover point)',
                  'm', -1e4, 1e4),
    ParameterSpec('mission.segment_duration_s', 0.0,
                  'nominal mission: duration of each leg (0 = shortest within the limits)', 's',
                  0.0, 1e4),
    ParameterSpec('mission.dwell_s', 0.0, 'nominal mission: hold at each waypoint', 's', 0.0,
                  1e5),
    ParameterSpec('mission.yaw_rad', 0.0, 'nominal mission: yaw reference (REP 103)', 'rad',
                  -math.pi, math.pi),
    ParameterSpec('landing.point_m', [0.0, 0.0, 0.0], 'landing point in odom', 'm', -1e4, 1e4,
                  length=3),
    ParameterSpec('landing.trajectory', 'plan',
                  "'plan' = planned from the state at the failure; 'case_a', 'case_b', "
                  "'case_c' = the paper's case studies (the landing trajectory given up front)",
                  choices=('plan', 'case_a', 'case_b', 'case_c')),
    ParameterSpec('landing.duration_s', 0.0,
                  'planned landing duration (0 = the shortest within the limits)', 's', 0.0,
                  1e4),
    ParameterSpec('landing.hold_s', 0.0,
                  'steady state at the landing point after a case trajectory (paper: A/B 10 s, '
                  'C 5 s); a planned landing holds its end point until disarmed', 's', 0.0, 1e4),
    ParameterSpec('landing.case_c_bulge_direction', [0.0, 0.0, 0.0],
                  'case C: direction in which the semicircle bulges ([0, 0, 0] = away from the '
                  'landing point, horizontal)', '', -1.0, 1.0, length=3),
    ParameterSpec('landing.case_c_points_m', [0.5, 0.5, 1.0, 0.5, 0.5, 0.5, 0.5, 0.5, 0.0],
                  "case C: p1, p2 (the obstacle, the semicircle's centre), p3 as printed in the "
                  'paper (x1, y1, z1, x2, ...)', 'm', -1e4, 1e4, length=9),
    ParameterSpec('limits.max_speed_mps', _LIMITS.max_speed_mps, 'planned speed limit', 'm/s',
                  1e-3, 100.0),
    ParameterSpec('limits.max_acceleration_mps2', _LIMITS.max_acceleration_mps2,
                  'planned acceleration limit', 'm/s^2', 1e-3, 100.0),
    ParameterSpec('limits.max_tilt_rad', _LIMITS.max_tilt_rad,
                  'tilt of the thrust axis the plan may need', 'rad', 1e-3, 1.5),
    ParameterSpec('limits.thrust_margin', _LIMITS.thrust_margin,
                  'thrust above hover the plan may use, fraction of m g', '', 1e-3, 10.0),
    LOOKAHEAD_PARAMETER,
    ParameterSpec('path_samples', 200, 'poses in the published planned path', '', 2, 100000),
) + STAMP_PARAMETERS


def _case_trajectory(name: str, landing_point: np.ndarray, hold_s: float,
                     bulge: list[float], points: list[float]) -> Trajectory:
    if name in ('case_a', 'case_b'):
        return case_a_trajectory(landing_point=landing_point, steady_state_s=hold_s)
    direction = None if not any(bulge) else bulge
    p1, p2, p3 = np.reshape(points, (3, 3))
    return case_c_trajectory(p1, p2, p3, landing_point=landing_point,
                             bulge_direction=direction, steady_state_s=hold_s)


@dataclass(frozen=True)
class PlannerSetup:
    """The planner's configuration: the control period and the mode manager's lookahead [ns],
    the nominal mission, the limits, the landing (point in odom, 'plan' or a case trajectory,
    planned duration, None = shortest), the yaw reference [rad] and the path's pose count."""

    period_ns: int
    lookahead_ns: int
    mission: Trajectory
    limits: LandingLimits
    yaw_rad: float
    landing_point_m: np.ndarray
    landing_kind: str
    landing_duration_s: float | None
    case: Trajectory | None
    path_samples: int
    waypoint_count: int


def planner_setup_from_parameters(values: dict) -> PlannerSetup:
    """The planner's setup from its declared parameters (ParameterError on a bad value)."""
    period_ns = round(values['control_period_s'] * 1e9)
    waypoints = values['mission.waypoints']
    if len(waypoints) % 3 != 0 or not waypoints:
        raise ParameterError(
            f"parameter 'mission.waypoints' has {len(waypoints)} values; valid: a multiple "
            'of 3 (x, y, z per waypoint)')
    landing_point = np.array(values['landing.point_m'])
    landing_kind = values['landing.trajectory']
    try:
        limits = LandingLimits(
            max_speed_mps=values['limits.max_speed_mps'],
            max_acceleration_mps2=values['limits.max_acceleration_mps2'],
            max_tilt_rad=values['limits.max_tilt_rad'],
            thrust_margin=values['limits.thrust_margin'])
        mission = nominal_mission(
            np.reshape(waypoints, (-1, 3)), values['mission.segment_duration_s'] or None,
            limits, values['mission.dwell_s'])
        case = None if landing_kind == 'plan' else _case_trajectory(
            landing_kind, landing_point, values['landing.hold_s'],
            values['landing.case_c_bulge_direction'], values['landing.case_c_points_m'])
    except ValueError as error:
        raise ParameterError(str(error)) from None
    return PlannerSetup(
        period_ns=period_ns, lookahead_ns=values['lookahead_periods'] * period_ns,
        mission=mission, limits=limits, yaw_rad=values['mission.yaw_rad'],
        landing_point_m=landing_point, landing_kind=landing_kind,
        landing_duration_s=values['landing.duration_s'] or None, case=case,
        path_samples=values['path_samples'], waypoint_count=len(waypoints) // 3)
