<?xml version="1.0"?>
<!--
  The direct-drive planar SCARA robot of Yao & Tomizuka, Section 4, eq. (40), as a URDF.

  Two revolute joints about the world z axis (gravity along -z does no work on them), base at
  x = -d = -0.5 m, link lengths l1 = 0.36 m and l2 = 0.24 m, a fixed frame "tool" at the end of
  link 2 with its x axis along the link. The inertials are one plausible choice giving the
  paper's beta = [m2 lc2 l1, m2 lc2^2 + I2, m1 lc1^2 + I1 + m2 l1^2 + m2 lc2^2 + I2]
  = [0.363, 0.353, 3.694]:
    link1: m1 = 15 kg, lc1 = 0.18 m, I1 = 2.2016 kg m^2 (motor of joint 2 included)
    link2: m2 = 121/24 kg, lc2 = 0.2 m, I2 = 0.353 - m2 lc2^2 kg m^2
  With UrdfRobot(coordinates="planar", parameters=["0.36*link2.mx", "link2.Izz",
  "link1.Izz + 0.1296*link2.m + link2.Izz"]) the model equals ScaraRobot((0.36, 0.24), (-0.5, 0)).
-->
<robot name="scara">
  <link name="world"/>
  <link name="base_link"/>
  <joint name="base_joint" type="fixed">
    <parent link="world"/>
    <child link="base_link"/>
    <origin xyz="-0.5 0 0" rpy="0 0 0"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0.18 0 0" rpy="0 0 0"/>
      <mass value="15"/>
      <inertia ixx="0.3" ixy="0" ixz="0" iyy="2.0" iyz="0" izz="2.2016"/>
    </inertial>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="100" velocity="10"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="5.041666666666667"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.16" iyz="0" izz="0.15133333333333333"/>
    </inertial>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.36 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="100" velocity="10"/>
  </joint>

  <link name="tool"/>
  <joint name="tool_joint" type="fixed">
    <parent link="link2"/>
    <child link="tool"/>
    <origin xyz="0.24 0 0" rpy="0 0 0"/>
  </joint>
</robot>
