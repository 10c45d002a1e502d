"""ROS 2 node of the planner: one source of references for the whole flight.

Driven by the mode manager's flight-mode heartbeat: for every birotor_msgs/FlightMode stamped
s it publishes the setpoint for s (birotor_msgs/TrajectorySetpoint), so the setpoint of a step
is ready one period before the controller needs it and the lock-step graph stays
deterministic. Before the failure the setpoints come from the nominal mission (a hover point
or waypoints). When the mode becomes EMERGENCY_LANDING the landing is planned from the
measured odometry the mode manager decided on (stamped s - lookahead; the node waits for
that exact sample); when it becomes RECOVERY (a late detection) the position of that
odometry is held at zero velocity until the mode manager declares the vehicle recovered
(EMERGENCY_LANDING: the landing is then planned from the recovered state), or, for the
paper's case studies (`landing.trajectory: case_a | case_b | case_c`), the given trajectory
starts. Each new plan is published as nav_msgs/Path (latched) for Foxglove. The
`plan_landing` service (birotor_msgs/PlanLanding) re-plans to a new landing point from the
current state; an infeasible request is refused with the reason and the plan stays.
"""

from __future__ import annotations

import math

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
import numpy as np
from rclpy.node import Node

from birotor_msgs.msg import FlightMode, TrajectorySetpoint
from birotor_msgs.srv import PlanLanding
from birotor_msgs_py import topics
from birotor_msgs_py.conversions import (
    InvalidMessageError,
    OdometrySample,
    flight_mode_sample,
    odometry_sample,
    odometry_stamp_ns,
    setpoint_cdr,
)
from birotor_msgs_py.executor import set_passive
from birotor_msgs_py.node_support import (
    ParameterError,
    ParameterSpec,
    declare_parameters,
    spin_node,
)
from birotor_msgs_py.stamps import from_nanoseconds
from birotor_planner.cases import case_a_trajectory, case_c_trajectory
from birotor_planner.landing import InfeasiblePlanError, LandingLimits
from birotor_planner.mission import nominal_mission
from birotor_planner.schedule import ReferenceSchedule

_LIMITS = LandingLimits()
_EMERGENCY_LANDING = 2  # FlightMode.MODE_EMERGENCY_LANDING
_RECOVERY = 5  # FlightMode.MODE_RECOVERY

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
    ParameterSpec('lookahead_periods', 2,
                  "the mode manager's lookahead: a mode stamped s was decided on the odometry "
                  'stamped s - lookahead_periods * control_period_s', '', 1, 10),
    ParameterSpec('path_samples', 200, 'poses in the published planned path', '', 2, 100000),
)


def _case_trajectory(name: str, landing_point: np.ndarray, hold_s: float,
                     bulge: list[float], points: list[float]):
    if name in ('case_a', 'case_b'):
        return case_a_trajectory(landing_point=landing_point, steady_state_s=hold_s)
    direction = None if not any(bulge) else bulge
    p1, p2, p3 = np.reshape(points, (3, 3))
    return case_c_trajectory(p1, p2, p3, landing_point=landing_point,
                             bulge_direction=direction, steady_state_s=hold_s)


class PlannerNode(Node):
    """Thin wrapper of birotor_planner.schedule.ReferenceSchedule."""

    def __init__(self, **node_options) -> None:
        """node_options go to rclpy's Node (context, parameter_overrides, ...)."""
        super().__init__('planner', **node_options)
        values = declare_parameters(self, PARAMETERS)
        self._period_ns = round(values['control_period_s'] * 1e9)
        self._lookahead_ns = values['lookahead_periods'] * self._period_ns
        waypoints = values['mission.waypoints']
        if len(waypoints) % 3 != 0 or not waypoints:
            raise ParameterError(
                f"parameter 'mission.waypoints' has {len(waypoints)} values; valid: a multiple "
                'of 3 (x, y, z per waypoint)')
        self._yaw = values['mission.yaw_rad']
        self._landing_point = np.array(values['landing.point_m'])
        self._landing_kind = values['landing.trajectory']
        self._landing_duration = values['landing.duration_s'] or None
        self._path_samples = values['path_samples']
        try:
            limits = LandingLimits(
                max_speed_mps=values['limits.max_speed_mps'],
                max_acceleration_mps2=values['limits.max_acceleration_mps2'],
                max_tilt_rad=values['limits.max_tilt_rad'],
                thrust_margin=values['limits.thrust_margin'])
            mission = nominal_mission(
                np.reshape(waypoints, (-1, 3)), values['mission.segment_duration_s'] or None,
                limits, values['mission.dwell_s'])
            self._case = None if self._landing_kind == 'plan' else _case_trajectory(
                self._landing_kind, self._landing_point, values['landing.hold_s'],
                values['landing.case_c_bulge_direction'], values['landing.case_c_points_m'])
        except ValueError as error:
            raise ParameterError(str(error)) from None
        self._schedule = ReferenceSchedule(mission, limits, self._landing_point)
        self._mode = None
        self._pending_plan_stamp_ns: int | None = None
        self._pending_is_hold = False  # the pending plan is the recovery's hold
        self._queued_stamps_ns: list[int] = []
        # Odometry as received (raw CDR), by stamp: read only when a plan needs it.
        self._odometry: dict[int, Odometry | bytes] = {}
        self._latest_odometry: Odometry | bytes | None = None
        self._setpoint_pub = self.create_publisher(
            TrajectorySetpoint, topics.TRAJECTORY_SETPOINT, topics.QOS_STREAM)
        self._path_pub = self.create_publisher(Path, topics.TRAJECTORY_PATH, topics.QOS_LATCHED)
        # Every period: the heartbeat in, the setpoint out, as CDR bytes (conversions).
        self.create_subscription(FlightMode, topics.FLIGHT_MODE, self._on_mode,
                                 topics.QOS_LATCHED_STREAM, raw=True)
        # The odometry is needed only at the switch (and for plan_landing): it does not wake
        # the node, except while a plan waits for the odometry of its switch (set_passive),
        # and only its stamp is read until then.
        self._odometry_sub = self.create_subscription(
            Odometry, topics.ODOMETRY, self._on_odometry, topics.QOS_STREAM, raw=True)
        set_passive(self._odometry_sub)
        self.create_service(PlanLanding, topics.PLAN_LANDING_SERVICE, self._on_plan_landing)
        self._publish_path()
        self.get_logger().info(
            f'planner ready: mission of {len(waypoints) // 3} waypoint(s), landing '
            f"'{self._landing_kind}' to {self._landing_point.tolist()}")

    # ---- inputs ---------------------------------------------------------------------------
    def _on_odometry(self, message: Odometry | bytes) -> None:
        try:
            stamp_ns = odometry_stamp_ns(message)
        except InvalidMessageError as error:
            self.get_logger().warning(f'invalid odometry ignored: {error}',
                                      throttle_duration_sec=1.0)
            return
        self._latest_odometry = message
        self._odometry[stamp_ns] = message
        for stamp in [s for s in self._odometry if s < stamp_ns - 50 * self._period_ns]:
            del self._odometry[stamp]
        if self._pending_plan_stamp_ns is not None:
            self._plan_and_publish(self._pending_plan_stamp_ns, self._pending_is_hold)

    def _read_odometry(self, message: Odometry | bytes | None) -> OdometrySample | None:
        """The sample of a kept odometry; None (and a warning) for none or an invalid one."""
        if message is None:
            return None
        try:
            return odometry_sample(message)
        except InvalidMessageError as error:
            self.get_logger().warning(f'invalid odometry ignored: {error}',
                                      throttle_duration_sec=1.0)
            return None

    def _on_mode(self, message: FlightMode | bytes) -> None:
        try:
            heartbeat = flight_mode_sample(message)
        except InvalidMessageError as error:
            self.get_logger().error(f'flight mode rejected: {error}', throttle_duration_sec=1.0)
            return
        stamp_ns = heartbeat.stamp_ns
        starts_landing = (heartbeat.mode == _EMERGENCY_LANDING
                          and self._mode != _EMERGENCY_LANDING)
        starts_recovery = heartbeat.mode == _RECOVERY and self._mode != _RECOVERY
        self._mode = heartbeat.mode
        if self._pending_plan_stamp_ns is not None:
            # Still waiting for the odometry of the switch: these setpoints follow the plan.
            self._queued_stamps_ns.append(stamp_ns)
            return
        if starts_landing or (starts_recovery and self._case is None):
            self._plan_and_publish(stamp_ns, hold=starts_recovery)
        else:
            self._publish_setpoint(stamp_ns)

    # ---- planning -------------------------------------------------------------------------
    def _plan_and_publish(self, stamp_ns: int, hold: bool = False) -> None:
        """Start the landing (hold: the recovery's hold) at the step stamped stamp_ns, then
        publish its setpoint."""
        if self._case is not None:
            self._pending_plan_stamp_ns = None
            self._schedule.use_landing_trajectory(self._case, stamp_ns * 1e-9)
            self.get_logger().info(
                f"landing trajectory '{self._landing_kind}' ({self._case.duration_s:g} s) "
                f'from t = {stamp_ns * 1e-9:.3f} s')
            self._publish_path()
            self._publish_setpoint(stamp_ns)
            return
        # Plan from the state the mode manager decided the switch on.
        state = self._read_odometry(self._odometry.get(stamp_ns - self._lookahead_ns))
        if state is None and stamp_ns == 0:
            state = self._read_odometry(self._latest_odometry)
        if state is None:
            self._pending_plan_stamp_ns = stamp_ns
            self._pending_is_hold = hold
            set_passive(self._odometry_sub, False)
            return
        self._pending_plan_stamp_ns = None
        set_passive(self._odometry_sub, True)
        if hold:
            self._schedule.hold_recovery(stamp_ns * 1e-9, state.position_m)
            self.get_logger().info(
                f'recovery: holding {np.round(state.position_m, 3)} m (the state at t = '
                f'{state.time_s:.3f} s, {np.round(state.velocity_mps, 3)} m/s) until recovered')
        else:
            report = self._schedule.plan_landing(state.time_s, state.position_m,
                                                 state.velocity_mps,
                                                 duration_s=self._landing_duration)
            fallback = f' (fallback: {report.fallback})' if report.fallback else ''
            line = (f'landing planned at t = {state.time_s:.3f} s from '
                    f'{np.round(state.position_m, 3)} m, {np.round(state.velocity_mps, 3)} '
                    f'm/s: {report.duration_s:.2f} s, limited by {report.limiting_factor}'
                    f'{fallback}')
            # One call site per severity: rclpy refuses a call site whose severity changes.
            if report.fallback:
                self.get_logger().warning(line)
            else:
                self.get_logger().info(line)
        self._publish_path()
        self._publish_setpoint(stamp_ns)
        for queued in self._queued_stamps_ns:  # heartbeats that came while waiting
            self._publish_setpoint(queued)
        self._queued_stamps_ns.clear()

    def _on_plan_landing(self, request: PlanLanding.Request,
                         response: PlanLanding.Response) -> PlanLanding.Response:
        state = self._read_odometry(self._latest_odometry)
        point = [request.landing_point.x, request.landing_point.y, request.landing_point.z]
        if state is None:
            response.accepted = False
            response.message = 'no odometry yet' if self._latest_odometry is None else \
                'the latest odometry is invalid'
            return response
        try:
            report = self._schedule.replan(state.time_s, state.position_m, state.velocity_mps,
                                           point, request.duration or None)
        except InfeasiblePlanError as error:
            response.accepted = False
            response.message = f'refused, current plan kept: {error}'
            self.get_logger().warning(f'plan_landing to {point}: {response.message}')
            return response
        response.accepted = True
        response.planned_duration = float(report.duration_s)
        response.message = (f'planned {report.duration_s:.2f} s (limited by '
                            f'{report.limiting_factor})')
        self.get_logger().info(f'plan_landing to {point}: {response.message}')
        self._publish_path()
        return response

    # ---- outputs --------------------------------------------------------------------------
    def _publish_setpoint(self, stamp_ns: int) -> None:
        scheduled = self._schedule.sample(stamp_ns * 1e-9)
        p = scheduled.point
        self._setpoint_pub.publish(setpoint_cdr(
            stamp_ns, p.position, p.velocity, p.acceleration, p.jerk, p.snap, self._yaw,
            int(scheduled.phase), scheduled.plan_id))

    def _publish_path(self) -> None:
        trajectory = self._schedule.trajectory
        start_s = self._schedule.start_time_s
        path = Path()
        path.header.frame_id = topics.WORLD_FRAME
        path.header.stamp = from_nanoseconds(round(start_s * 1e9))
        times = np.linspace(0.0, max(trajectory.duration_s, 0.0), self._path_samples)
        samples = trajectory.sample_many(times)
        for t, position in zip(times, samples.position, strict=True):
            pose = PoseStamped()
            pose.header.frame_id = topics.WORLD_FRAME
            pose.header.stamp = from_nanoseconds(round((start_s + t) * 1e9))
            pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = (
                float(v) for v in position)
            pose.pose.orientation.w = 1.0
            path.poses.append(pose)
        self._path_pub.publish(path)


def main(args: list[str] | None = None) -> int:
    return spin_node(PlannerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
