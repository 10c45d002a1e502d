"""Topic names and QoS profiles of the birotor graph (docs/conventions.md, 'Topics').

QoS chosen on purpose:
* streams (odometry, commands, setpoints, diagnostics) are RELIABLE: in lock-step the
  simulator waits for each command, and the recorder must lose nothing; the history of 100
  gives a slow subscriber (the recorder) slack at many times real time;
* state that a late subscriber must see (flight mode, planned path, injected faults,
  touchdown) is latched: RELIABLE + TRANSIENT_LOCAL (nav2 publishes amcl_pose this way);
* /clock is what rclpy's time source subscribes with (best effort would drop ticks in
  lock-step, so the simulator publishes it RELIABLE, which best-effort readers accept).
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# The frames (REP 105) are defined with the samples and the names in topic_names, which the
# in-process engine and the bag readers need without ROS.
from birotor_msgs_py.samples import BODY_FRAME, WORLD_FRAME  # noqa: F401
from birotor_msgs_py.topic_names import (  # noqa: F401
    CLOCK,
    CONTROLLER_STATE,
    DISARM_SERVICE,
    FAILURE_DETECTOR_STATE,
    FAULT_INJECTED,
    FAULT_TRIGGERED,
    FLIGHT_MODE,
    INJECT_FAULT_SERVICE,
    MOTOR_FAILURE,
    ODOMETRY,
    ODOMETRY_GROUND_TRUTH,
    PLAN_LANDING_SERVICE,
    ROTOR_SPEEDS_APPLIED,
    ROTOR_SPEEDS_COMMAND,
    TOUCHDOWN,
    TRAJECTORY_PATH,
    TRAJECTORY_SETPOINT,
    VEHICLE_MARKERS,
    VEHICLE_TRAIL,
    VEHICLE_TRANSFORM,
)

QOS_STREAM = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=100,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
QOS_LATCHED = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
QOS_LATCHED_LIST = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
# The flight-mode heartbeat: latched, with a deep history so that at many times real time no
# step's mode is overwritten before every reader has it (the lock-step graph waits for it).
QOS_LATCHED_STREAM = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=100,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Operator commands (the motor-failure trigger): reliable, as `ros2 topic pub` offers.
QOS_COMMAND = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
QOS_CLOCK = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
