<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>birotor_tools</name>
  <version>0.1.0</version>
  <description>Workspace tools: MCAP recorder and player in the rosbag2 layout, scenario launcher, report, and a minimal ros2 command for environments without ros2cli.</description>
  <maintainer email="maintainers@birotor-project.org">birotor maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>birotor_msgs</exec_depend>
  <!-- the in-process engine (engine.py) runs their cores -->
  <exec_depend>birotor_sim</exec_depend>
  <exec_depend>birotor_control</exec_depend>
  <exec_depend>birotor_planner</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
