<?xml version="1.0"?>
<!--
  The pay-loaded 2-link manipulator of the paper (its Table of parameters, Fig. 1).

  L1 = 0.4 m, L2 = 0.25 m; m1 = 29.58 kg, m2 = 15 kg; I1 = 0.416739 kg m^2 and
  I2 = 0.205625 kg m^2 about each link's centre of mass, about the joint axis; motor capacity
  U1 = 25 N m and U2 = 9 N m, written as the joints' effort limits.

  ASSUMPTION: the paper does not give the centres of mass. They are placed at mid-link,
  Lc1 = L1/2 = 0.2 m and Lc2 = L2/2 = 0.125 m.

  Frames: the arm moves in the world x-z plane. Both joint axes are -y, so that a positive
  joint angle turns the link from the world x axis towards +z: q1 is measured from the
  horizontal x axis, positive upward, and q2 from link 1. With gravity along -z of the world
  this gives G(q) of eq (12) exactly.

  The payload is a point mass at the origin of the massless link `payload`, fixed at the tip
  of link 2. Its mass is not in this file: the toolkit adds it at run time.

  The inertia about the axes other than the joint axis (Ixx, Izz) does not enter the planar
  dynamics; they are set to the values of a slender rod along x, consistent with Iyy.
-->
<robot name="two_link_payload">
  <material name="steel"><color rgba="0.55 0.58 0.62 1"/></material>
  <material name="blue"><color rgba="0.15 0.35 0.75 1"/></material>
  <material name="orange"><color rgba="0.95 0.45 0.10 1"/></material>

  <link name="base_link">
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.045" length="0.08"/></geometry>
      <material name="steel"/>
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="25" velocity="10"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="29.58"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.416739" iyz="0" izz="0.416739"/>
    </inertial>
    <visual>
      <origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.03" length="0.4"/></geometry>
      <material name="blue"/>
    </visual>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="9" velocity="10"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.125 0 0" rpy="0 0 0"/>
      <mass value="15"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.205625" iyz="0" izz="0.205625"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.035" length="0.07"/></geometry>
      <material name="steel"/>
    </visual>
    <visual>
      <origin xyz="0.125 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.022" length="0.25"/></geometry>
      <material name="blue"/>
    </visual>
  </link>

  <joint name="payload_joint" type="fixed">
    <parent link="link2"/>
    <child link="payload"/>
    <origin xyz="0.25 0 0" rpy="0 0 0"/>
  </joint>

  <link name="payload">
    <visual>
      <geometry><sphere radius="0.04"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
</robot>
