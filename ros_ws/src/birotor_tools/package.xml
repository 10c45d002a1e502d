<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>birotor_tools</name>
  <version>0.1.0</version>
  <description>Workspace tools: MCAP recorder and player in the rosbag2 layout, scenario launcher, report, and a minimal ros2 command for environments without ros2cli.</description>
  <maintainer email="maintainers@birotor-project.org">birotor maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>birotor_msgs</exec_depend>
  <exec_depend>birotor_node_kit</exec_depend>
  <!-- the in-process engine (engine.py) runs their cores -->
  <exec_depend>birotor_sim</exec_depend>
  <exec_depend>birotor_control</exec_depend>
  <exec_depend>birotor_planner</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- from PyPI (requirements-py.txt; keys rosdistro lacks are in ros_ws/rosdep.yaml): the
       bag format, campaigns, the Foxglove bridge -->
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>mcap-ros2-support</exec_depend>
  <exec_depend>python3-pyarrow-pip</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-distributed-pip</exec_depend>
  <exec_depend>python3-foxglove-sdk-pip</exec_depend>
  <!-- foxglove_client.py: a Foxglove WebSocket client for scripts and the bridge's tests -->
  <exec_depend>python3-websockets</exec_depend>
  <test_depend>rosidl_parser</test_depend>
  <test_depend>python3-pandas</test_depend>
  <test_depend>python3-rosbags-pip</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
