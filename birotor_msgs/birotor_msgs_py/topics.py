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

# The frames (REP 105) are defined with the samples, which need them without ROS.
from birotor_msgs_py.samples import BODY_FRAME, WORLD_FRAME  # noqa: F401

CLOCK = '/clock'
ODOMETRY = 'odometry'
ODOMETRY_GROUND_TRUTH = 'odometry/ground_truth'
ROTOR_SPEEDS_COMMAND = 'rotor_speeds/command'
ROTOR_SPEEDS_APPLIED = 'rotor_speeds/applied'
FAULT_INJECTED = 'fault/injected'
FLIGHT_MODE = 'flight_mode'
TRAJECTORY_SETPOINT = 'trajectory/setpoint'
TRAJECTORY_PATH = 'trajectory/path'
CONTROLLER_STATE = 'controller/state'
FAILURE_DETECTOR_STATE = 'failure_detector/state'
TOUCHDOWN = 'touchdown'
VEHICLE_TRANSFORM = 'vehicle/transform'
VEHICLE_MARKERS = 'vehicle/markers'
VEHICLE_TRAIL = 'vehicle/trail'
INJECT_FAULT_SERVICE = 'inject_fault'
DISARM_SERVICE = 'disarm'
PLAN_LANDING_SERVICE = 'plan_landing'
# PX4-Gazebo-style propeller-failure trigger (std_msgs/Int32: motor 1..4, 0 restores).
MOTOR_FAILURE = 'motor_failure/motor_number'
# What the simulator applied for that trigger (birotor_msgs/MotorFault, the onset it took
# effect at): the ground truth a recorded run is scored against; no flight software reads it.
FAULT_TRIGGERED = 'fault/triggered'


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
