<?xml version="1.0"?>
<!--
  The 2-DOF arm of the paper (Parra-Vega et al., IFAC 2005, section 7).

  It moves in the vertical x-z plane; gravity is -z.  Both joints turn about
  -y, so that a positive angle turns the link from +x towards +z and the tip is
      x = L1 cos q1 + L2 cos(q1 + q2),   z = L1 sin q1 + L2 sin(q1 + q2).
  m1 = 8.3 kg, m2 = 5 kg, L1 = 0.45 m, L2 = 0.30 m, Lc1 = 0.27 m, Lc2 = 0.28 m,
  I1 = 0.025 kg m^2, I2 = 0.008 kg m^2 (about each centre of mass, normal to
  the plane: iyy).  ixx is tiny and izz = iyy, as for slender links along x;
  neither enters the planar dynamics.
-->
<robot name="paper_2dof">
  <link name="base_link"/>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14159" upper="3.14159" effort="200" velocity="10"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0.27 0 0" rpy="0 0 0"/>
      <mass value="8.3"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.025" iyz="0" izz="0.025"/>
    </inertial>
    <visual>
      <origin xyz="0.225 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.02" length="0.45"/></geometry>
      <material name="orange"><color rgba="0.95 0.45 0.1 1"/></material>
    </visual>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.45 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14159" upper="3.14159" effort="200" velocity="10"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.28 0 0" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.008" iyz="0" izz="0.008"/>
    </inertial>
    <visual>
      <origin xyz="0.15 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.015" length="0.30"/></geometry>
      <material name="orange"><color rgba="0.95 0.45 0.1 1"/></material>
    </visual>
  </link>

  <joint name="tip_joint" type="fixed">
    <parent link="link2"/>
    <child link="tip"/>
    <origin xyz="0.30 0 0" rpy="0 0 0"/>
  </joint>

  <link name="tip"/>
</robot>
