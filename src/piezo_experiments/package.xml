<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>piezo_experiments</name>
  <version>0.1.0</version>
  <description>Offline experiments on the piezo_hysteresis core: the paper's closed loop and table, and MPI fits of recordings, with the nodes' shipped parameter files.</description>
  <maintainer email="maintainers@piezo-mpi.invalid">piezo_mpi maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>piezo_hysteresis</exec_depend>
  <exec_depend>piezo_recordings</exec_depend>
  <exec_depend>piezo_compensator</exec_depend>
  <exec_depend>trajectory_planner</exec_depend>
  <exec_depend>piezo_ros</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
