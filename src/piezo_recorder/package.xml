<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>piezo_recorder</name>
  <version>0.1.0</version>
  <description>Node recorder: the loop's topics to a rosbag2 (mcap) through rosbags, closed cleanly on SIGINT and SIGTERM.</description>
  <maintainer email="maintainers@piezo-mpi.invalid">piezo_mpi maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>piezo_hysteresis</exec_depend>
  <exec_depend>piezo_recordings</exec_depend>
  <exec_depend>piezo_ros</exec_depend>
  <exec_depend>piezo_msgs</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
