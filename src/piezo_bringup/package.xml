<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>piezo_bringup</name>
  <version>0.1.0</version>
  <description>Bringing the tracking loop up: the launch file, run_loop (the loop's processes and a bag), the demo, the tracking report of a bag, and one configuration through ROS against offline.</description>
  <maintainer email="maintainers@piezo-mpi.invalid">piezo_mpi maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>piezo_hysteresis</exec_depend>
  <exec_depend>piezo_recordings</exec_depend>
  <exec_depend>piezo_experiments</exec_depend>
  <exec_depend>piezo_sim</exec_depend>
  <exec_depend>piezo_compensator</exec_depend>
  <exec_depend>piezo_identifier</exec_depend>
  <exec_depend>trajectory_planner</exec_depend>
  <exec_depend>piezo_recorder</exec_depend>
  <exec_depend>piezo_ros</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
