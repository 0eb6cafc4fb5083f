<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>piezo_sim</name>
  <version>0.1.0</version>
  <description>Simulated Cedrat XYZ200M stage node: three MPI + creep axes, amplifier, strain-gauge sensor with noise and quantisation.</description>
  <maintainer email="maintainers@piezo-mpi.invalid">piezo_mpi maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>piezo_msgs</exec_depend>
  <exec_depend>piezo_hysteresis</exec_depend>
  <exec_depend>piezo_ros</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>piezo_experiments</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
