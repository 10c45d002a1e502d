<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>birotor_node_kit</name>
  <version>0.1.0</version>
  <description>What the birotor nodes are built with: parameter tables with descriptors and validation, the Jazzy main() and its spinning, a static single-threaded executor, a CDR codec for raw subscriptions, time stamps, per-callback profiling. It knows no birotor message.</description>
  <maintainer email="maintainers@birotor-project.org">birotor maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rosidl_parser</exec_depend>
  <!-- processes.executable_path: the lookup of ros2 run -->
  <exec_depend>ament_index_python</exec_depend>
  <!-- jit.py: the cores' numeric kernels compiled when numba is there -->
  <exec_depend>python3-numba</exec_depend>
  <test_depend>std_msgs</test_depend>
  <test_depend>python3-numpy</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
