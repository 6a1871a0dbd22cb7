<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>adaptive_force_control_ros</name>
  <version>0.1.0</version>
  <description>ROS 2 nodes of the adaptive motion and force controller: plant simulator, trajectory generator, adaptive controller and an MCAP recorder; plus ROS-free analysis of the recorded bags.</description>
  <maintainer email="maintainers@adaptive-force-control.dev">Adaptive force control maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>adaptive_force_control</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
