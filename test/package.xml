<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>piezo_system_tests</name>
  <version>0.1.0</version>
  <description>Workspace-level tests: generated messages, command-line entry points and the multi-process tracking loop.</description>
  <maintainer email="maintainers@piezo-mpi.invalid">piezo_mpi maintainers</maintainer>
  <license>Apache-2.0</license>

  <test_depend>piezo_msgs</test_depend>
  <test_depend>piezo_hysteresis</test_depend>
  <test_depend>piezo_ros</test_depend>
  <test_depend>piezo_recordings</test_depend>
  <test_depend>piezo_experiments</test_depend>
  <test_depend>piezo_bringup</test_depend>
  <test_depend>piezo_recorder</test_depend>
  <test_depend>python3-yaml</test_depend>
  <!-- The loop these tests start runs the nodes of every package (and colcon then tests
       them first: the identifier's fuzz test, run beside these loops, once took 24 min). -->
  <test_depend>piezo_compensator</test_depend>
  <test_depend>piezo_identifier</test_depend>
  <test_depend>piezo_sim</test_depend>
  <test_depend>trajectory_planner</test_depend>
  <test_depend>rclpy</test_depend>
  <test_depend>rcl_interfaces</test_depend>
  <test_depend>launch_ros</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-numpy</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
