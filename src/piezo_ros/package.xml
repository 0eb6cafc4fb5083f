<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>piezo_ros</name>
  <version>0.1.0</version>
  <description>ROS 2 glue shared by the piezo nodes: QoS profiles, conversion between the core's objects and piezo_msgs, parameter declaration with ranges and live retuning, the readiness handshake, diagnostics, the main() pattern.</description>
  <maintainer email="maintainers@piezo-mpi.invalid">piezo_mpi maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>piezo_hysteresis</exec_depend>
  <exec_depend>piezo_msgs</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
