"""Topic and service names of the birotor graph, without ROS (topics.py adds the QoS).

Names are relative, so that a namespace prefixes them; :func:`absolute` gives the name as a
run in the root namespace publishes it, which is what bags record and what the launcher's
start gate and the in-process engine use.
"""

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


def absolute(name: str) -> str:
    """The name in the root namespace: '/' + name (an absolute name is kept)."""
    return name if name.startswith('/') else '/' + name
