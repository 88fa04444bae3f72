<?xml version="1.0"?>
<!--
  The course notes' planar 2-DoF arm (L4 (4.1)-(4.5), L6 6.1), as a fixed-base URDF.

  Parameters (robolab_ros.manipulator.planar.Planar2DofParams defaults are the same numbers):
    l1 = 0.5 m    link 1 length (joint_1 -> joint_2)
    l2 = 0.4 m    link 2 length (joint_2 -> tip)
    m1 = 2.0 kg   point mass at joint 2, carried by link_1 (6.1 assumption 1)
    m2 = 1.0 kg   point mass at the endpoint, carried by link_2 (6.1 assumption 2)
    links massless (assumption 3), no joint friction or damping (assumption 4).

  Frames: the arm moves in the x-z plane of base_link (z up, gravity -z); both joint axes are
  -y, so a positive q lifts the arm. The notes' (x, y) are base_link's (x, z):
    x = l1 cos q1 + l2 cos(q1 + q2),  z = l1 sin q1 + l2 sin(q1 + q2)   (4.3)
  The endpoint frame 'tip' is a massless link on a fixed joint at the end of link 2.

  Tiny inertias: each point mass carries a rotational inertia of 1e-4 kg m^2 about every axis
  through itself (a simulator cannot integrate a body with zero inertia). In the planar motion
  only the axis-y entry acts; it adds 2e-4 kg m^2 to M11, 1e-4 to M12 and M22 (< 0.05 % of
  M), and the closed-form model includes it exactly (Planar2DofParams.i1, .i2).
  Visual shapes only, no collision shapes.
-->
<robot name="planar_2dof">
  <material name="grey"><color rgba="0.6 0.6 0.6 1.0"/></material>
  <material name="orange"><color rgba="1.0 0.5 0.1 1.0"/></material>
  <material name="blue"><color rgba="0.2 0.4 0.9 1.0"/></material>

  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.04" length="0.06"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <joint name="joint_1" type="revolute">
    <parent link="base_link"/>
    <child link="link_1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="50.0" velocity="10.0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>

  <link name="link_1">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/>
    </inertial>
    <visual>
      <origin xyz="0.25 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.015" length="0.5"/></geometry>
      <material name="orange"/>
    </visual>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="blue"/>
    </visual>
  </link>

  <joint name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="50.0" velocity="10.0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>

  <link name="link_2">
    <inertial>
      <origin xyz="0.4 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/>
    </inertial>
    <visual>
      <origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.012" length="0.4"/></geometry>
      <material name="orange"/>
    </visual>
    <visual>
      <origin xyz="0.4 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.03"/></geometry>
      <material name="blue"/>
    </visual>
  </link>

  <joint name="tip_joint" type="fixed">
    <parent link="link_2"/>
    <child link="tip"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
  </joint>

  <link name="tip">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
</robot>
