<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>adaptive_force_control</name>
  <version>0.1.0</version>
  <description>ROS-free core of Yao and Tomizuka's adaptive motion and force controller for robots in constrained motion: models, surfaces, task-space dynamics, the adaptive law, a sampled-data plant, trajectories and an in-process experiment runner.</description>
  <maintainer email="maintainers@adaptive-force-control.dev">Adaptive force control maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
