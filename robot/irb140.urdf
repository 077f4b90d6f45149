<?xml version="1.0"?>
<!--
  ABB IRB140 (6 kg, 0.81 m reach) for the regrasp cell.
  Written for this project from the published kinematic facts: joint origins, joint limits
  and maximum joint speeds. Geometry is primitive boxes and cylinders sized to envelope the
  real arm; no vendor meshes. Visual and collision geometry are the same primitives.
  Units: metres, radians, rad/s. Effort is not used by the cell (set to 0).
  The flange frame tool0 has z along the tool axis; the gripper attaches there.
-->
<robot name="abb_irb140">
  <material name="abb_orange"><color rgba="0.93 0.45 0.13 1"/></material>
  <material name="graphite"><color rgba="0.25 0.25 0.27 1"/></material>
  <link name="base_link">
    <!-- foot plate and J1 motor -->
    <visual><origin xyz="0 0 0.052" rpy="0 0 0"/><geometry><box size="0.30 0.30 0.104"/></geometry><material name="graphite"/></visual>
    <collision><origin xyz="0 0 0.052" rpy="0 0 0"/><geometry><box size="0.30 0.30 0.104"/></geometry></collision>
  </link>
  <link name="link_1">
    <!-- rotating column -->
    <visual><origin xyz="0 0 0.10" rpy="0 0 0"/><geometry><cylinder radius="0.12" length="0.2"/></geometry><material name="abb_orange"/></visual>
    <collision><origin xyz="0 0 0.10" rpy="0 0 0"/><geometry><cylinder radius="0.12" length="0.2"/></geometry></collision>
    <!-- shoulder housing with the J2 motor -->
    <visual><origin xyz="0.06 0 0.24" rpy="0 0 0"/><geometry><box size="0.20 0.28 0.16"/></geometry><material name="abb_orange"/></visual>
    <collision><origin xyz="0.06 0 0.24" rpy="0 0 0"/><geometry><box size="0.20 0.28 0.16"/></geometry></collision>
  </link>
  <link name="link_2">
    <!-- upper arm -->
    <visual><origin xyz="0 0 0.18" rpy="0 0 0"/><geometry><box size="0.10 0.16 0.46"/></geometry><material name="abb_orange"/></visual>
    <collision><origin xyz="0 0 0.18" rpy="0 0 0"/><geometry><box size="0.10 0.16 0.46"/></geometry></collision>
  </link>
  <link name="link_3">
    <!-- elbow housing with the J3 and J4 motors -->
    <visual><origin xyz="0.02 0 0" rpy="0 0 0"/><geometry><box size="0.28 0.16 0.14"/></geometry><material name="abb_orange"/></visual>
    <collision><origin xyz="0.02 0 0" rpy="0 0 0"/><geometry><box size="0.28 0.16 0.14"/></geometry></collision>
  </link>
  <link name="link_4">
    <!-- forearm tube -->
    <visual><origin xyz="-0.12 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.055" length="0.2"/></geometry><material name="abb_orange"/></visual>
    <collision><origin xyz="-0.12 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.055" length="0.2"/></geometry></collision>
    <!-- wrist fork -->
    <visual><origin xyz="0.01 0 0" rpy="0 0 0"/><geometry><box size="0.06 0.11 0.08"/></geometry><material name="abb_orange"/></visual>
    <collision><origin xyz="0.01 0 0" rpy="0 0 0"/><geometry><box size="0.06 0.11 0.08"/></geometry></collision>
  </link>
  <link name="link_5">
    <!-- wrist body around the J5 axis -->
    <visual><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.04" length="0.09"/></geometry><material name="abb_orange"/></visual>
    <collision><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.04" length="0.09"/></geometry></collision>
    <!-- wrist nose -->
    <visual><origin xyz="0.025 0 0" rpy="0 0 0"/><geometry><box size="0.05 0.07 0.07"/></geometry><material name="abb_orange"/></visual>
    <collision><origin xyz="0.025 0 0" rpy="0 0 0"/><geometry><box size="0.05 0.07 0.07"/></geometry></collision>
  </link>
  <link name="link_6">
    <!-- tool flange -->
    <visual><origin xyz="-0.006 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.032" length="0.012"/></geometry><material name="graphite"/></visual>
    <collision><origin xyz="-0.006 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.032" length="0.012"/></geometry></collision>
  </link>
  <link name="tool0"/>
  <joint name="joint_1" type="revolute">
    <parent link="base_link"/><child link="link_1"/>
    <origin xyz="0 0 0.104" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <!-- -180° … 180°, 200 °/s -->
    <limit lower="-3.141592653589793" upper="3.141592653589793" velocity="3.490658503988659" effort="0"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/><child link="link_2"/>
    <origin xyz="0.070 0 0.248" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <!-- -90° … 110°, 200 °/s -->
    <limit lower="-1.5707963267948966" upper="1.9198621771937625" velocity="3.490658503988659" effort="0"/>
  </joint>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/><child link="link_3"/>
    <origin xyz="0 0 0.360" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <!-- -230° … 50°, 260 °/s -->
    <limit lower="-4.014257279586958" upper="0.8726646259971648" velocity="4.537856055185257" effort="0"/>
  </joint>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/><child link="link_4"/>
    <origin xyz="0.380 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <!-- -200° … 200°, 360 °/s -->
    <limit lower="-3.490658503988659" upper="3.490658503988659" velocity="6.283185307179586" effort="0"/>
  </joint>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/><child link="link_5"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <!-- -115° … 115°, 360 °/s -->
    <limit lower="-2.007128639793479" upper="2.007128639793479" velocity="6.283185307179586" effort="0"/>
  </joint>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/><child link="link_6"/>
    <origin xyz="0.065 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <!-- -400° … 400°, 450 °/s -->
    <limit lower="-6.981317007977318" upper="6.981317007977318" velocity="7.853981633974483" effort="0"/>
  </joint>
  <joint name="joint_6-tool0" type="fixed">
    <parent link="link_6"/><child link="tool0"/>
    <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
  </joint>
</robot>
