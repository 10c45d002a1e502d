"""ROS 2 node of the planner: one source of references for the whole flight.

Driven by the mode manager's flight-mode heartbeat: for every birotor_msgs/FlightMode stamped
s it publishes the setpoint for s (birotor_msgs/TrajectorySetpoint), so the setpoint of a step
is ready one period before the controller needs it and the lock-step graph stays
deterministic. Before the failure the setpoints come from the nominal mission (a hover point
or waypoints). When the mode becomes EMERGENCY_LANDING the landing is planned from the
measured odometry the mode manager decided on (stamped s - lookahead; the node waits for
that exact sample), or, for the
paper's case studies (`landing.trajectory: case_a | case_b | case_c`), the given trajectory
starts. Each new plan is published as nav_msgs/Path (latched) for Foxglove. The
`plan_landing` service (birotor_msgs/PlanLanding) re-plans to a new landing point from the
current state; an infeasible request is refused with the reason and the plan stays.
"""

from __future__ import annotations

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
import numpy as np
from rclpy.node import Node

from birotor_msgs.msg import FlightMode, TrajectorySetpoint
from birotor_msgs.srv import PlanLanding
from birotor_msgs_py import topics
from birotor_msgs_py.conversions import (
    flight_mode_sample,
    odometry_sample,
    odometry_stamp_ns,
    setpoint_cdr,
)
from birotor_msgs_py.samples import InvalidMessageError, OdometrySample
from birotor_node_kit.executor import set_passive
from birotor_node_kit.node_support import StampCheck, declare_parameters, spin_node
from birotor_node_kit.stamps import from_nanoseconds
from birotor_planner.landing import InfeasiblePlanError
from birotor_planner.planner_core import LandingStarted, PlannerCore, PlannerReaction
from birotor_planner.planner_parameters import PARAMETERS, planner_setup_from_parameters


class PlannerNode(Node):
    """Thin wrapper of birotor_planner.schedule.ReferenceSchedule."""

    def __init__(self, **node_options) -> None:
        """node_options go to rclpy's Node (context, parameter_overrides, ...)."""
        super().__init__('planner', **node_options)
        values = declare_parameters(self, PARAMETERS)
        self._stamps = StampCheck(self, values)
        setup = planner_setup_from_parameters(values)
        self._lookahead_ns = setup.lookahead_ns
        self._yaw = setup.yaw_rad
        self._landing_point = setup.landing_point_m
        self._landing_kind = setup.landing_kind
        self._core = PlannerCore(setup, self._read_odometry)
        self._schedule = self._core.schedule
        # Odometry is kept as received (raw CDR), by stamp: read only when a plan needs it.
        self._odometry_passive = True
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
        set_passive(self._odometry_sub, self._odometry_passive)
        self.create_service(PlanLanding, topics.PLAN_LANDING_SERVICE, self._on_plan_landing)
        self._publish_path()
        self.get_logger().info(
            f'planner ready: mission of {setup.waypoint_count} waypoint(s), landing '
            f"'{self._landing_kind}' to {self._landing_point.tolist()}")

    # ---- inputs ---------------------------------------------------------------------------
    def _on_odometry(self, message: Odometry | bytes) -> None:
        try:
            stamp_ns = odometry_stamp_ns(message)
        except InvalidMessageError as error:
            self.get_logger().warning(f'invalid odometry ignored: {error}',
                                      throttle_duration_sec=1.0)
            return
        if self._stamps.refuses(stamp_ns, 'odometry'):
            return  # it would prune every real sample kept for the landing plan
        self._react(self._core.add_odometry(stamp_ns, message))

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
        if self._stamps.refuses(heartbeat.stamp_ns, 'flight mode', self._lookahead_ns):
            return
        self._react(self._core.on_heartbeat(heartbeat.stamp_ns, heartbeat.mode))

    def _react(self, reaction: PlannerReaction) -> None:
        """Log and publish a started landing's path, then the setpoints asked for."""
        landing = reaction.landing
        if landing is not None:
            self._log_landing(landing)
            self._publish_path()
        for stamp_ns in reaction.setpoint_stamps_ns:
            self._publish_setpoint(stamp_ns)
        passive = not self._core.waiting_for_odometry
        if passive != self._odometry_passive:
            # While a plan waits for the odometry of its switch, odometry wakes the node.
            self._odometry_passive = passive
            set_passive(self._odometry_sub, passive)

    def _log_landing(self, landing: LandingStarted) -> None:
        start_s = landing.stamp_ns * 1e-9
        state, report = landing.state, landing.report
        if landing.hold:
            self.get_logger().info(
                f'recovery: holding {np.round(state.position_m, 3)} m (the state at t = '
                f'{state.time_s:.3f} s, {np.round(state.velocity_mps, 3)} m/s) until recovered')
            return
        if report is None:
            self.get_logger().info(
                f"landing trajectory '{self._landing_kind}' "
                f'({self._core.setup.case.duration_s:g} s) from t = {start_s:.3f} s')
            return
        fallback = f' (fallback: {report.fallback})' if report.fallback else ''
        line = (f'landing planned at t = {state.time_s:.3f} s from '
                f'{np.round(state.position_m, 3)} m, {np.round(state.velocity_mps, 3)} m/s: '
                f'{report.duration_s:.2f} s, limited by {report.limiting_factor}{fallback}')
        # One call site per severity: rclpy refuses a call site whose severity changes.
        if report.fallback:
            self.get_logger().warning(line)
        else:
            self.get_logger().info(line)

    def _on_plan_landing(self, request: PlanLanding.Request,
                         response: PlanLanding.Response) -> PlanLanding.Response:
        latest = self._core.latest_odometry
        state = self._read_odometry(latest)
        point = [request.landing_point.x, request.landing_point.y, request.landing_point.z]
        if state is None:
            response.accepted = False
            response.message = 'no odometry yet' if latest is None else \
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
        scheduled = self._core.setpoint(stamp_ns)
        p = scheduled.point
        self._setpoint_pub.publish(setpoint_cdr(
            stamp_ns, p.position, p.velocity, p.acceleration, p.jerk, p.snap, self._yaw,
            int(scheduled.phase), scheduled.plan_id))

    def _publish_path(self) -> None:
        start_s, times, positions = self._core.path()
        path = Path()
        path.header.frame_id = topics.WORLD_FRAME
        path.header.stamp = from_nanoseconds(round(start_s * 1e9))
        for t, position in zip(times, positions, strict=True):
            pose = PoseStamped()
            pose.header.frame_id = topics.WORLD_FRAME
            pose.header.stamp = from_nanoseconds(round((start_s + t) * 1e9))
            pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = (
                float(v) for v in position)
            pose.pose.orientation.w = 1.0
            path.poses.append(pose)
        self._path_pub.publish(path)


def main(args: list[str] | None = None) -> int:
    """``ros2 run birotor_planner planner``: spin the node until Ctrl-C; the exit code."""
    return spin_node(PlannerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
