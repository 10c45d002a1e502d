cmake_minimum_required(VERSION 3.8)
project(birotor_msgs)

find_package(ament_cmake REQUIRED)
find_package(ament_cmake_python REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ControllerState.msg"
  "msg/FailureDetectorState.msg"
  "msg/FlightMode.msg"
  "msg/MotorFault.msg"
  "msg/Touchdown.msg"
  "msg/TrajectorySetpoint.msg"
  "srv/Disarm.srv"
  "srv/InjectFault.srv"
  "srv/PlanLanding.srv"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs
)

# Python helpers about these interfaces (topic names, QoS, conversions), like
# sensor_msgs_py for sensor_msgs.
ament_python_install_package(birotor_msgs_py)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
