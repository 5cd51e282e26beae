<?xml version="1.0"?>
<!--
  The two-link planar arm of "Optimize the parameters of the PID controller using genetic
  algorithm for robot manipulators" (section 4.1).

  Point masses m1 = m2 = 5 kg at the tips of links l1 = l2 = 0.34 m. Both joints turn about y;
  each link points along its own +z, so q = 0 is straight up (the paper measures angles from
  the upward vertical) and gravity acts along -z. The rotational inertia is near zero so that
  Pinocchio's M(q) and G(q) match the paper's point-mass closed form to about 1e-6.
  The effort limits are far above what the paper's gains ask for: the paper has no saturation.
-->
<robot name="two_link_arm">
  <material name="base_grey"><color rgba="0.35 0.35 0.38 1"/></material>
  <material name="link_blue"><color rgba="0.20 0.45 0.80 1"/></material>
  <material name="link_orange"><color rgba="0.90 0.55 0.15 1"/></material>
  <material name="mass_dark"><color rgba="0.15 0.15 0.15 1"/></material>

  <link name="base_link">
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.04" length="0.08"/></geometry>
      <material name="base_grey"/>
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="1000" velocity="100"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0 0 0.34" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.17" rpy="0 0 0"/>
      <geometry><cylinder radius="0.015" length="0.34"/></geometry>
      <material name="link_blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.34" rpy="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
      <material name="mass_dark"/>
    </visual>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.34" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="1000" velocity="100"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0 0 0.34" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.17" rpy="0 0 0"/>
      <geometry><cylinder radius="0.015" length="0.34"/></geometry>
      <material name="link_orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.34" rpy="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
      <material name="mass_dark"/>
    </visual>
  </link>
</robot>
