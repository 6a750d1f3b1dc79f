<?xml version="1.0"?>
<!--
  A valid backhoe-shaped arm written with unusual but legal conventions, to check that the
  loader and the kinematics are generic and not tied to the shipped robots:
  - the root is a bare "world" link; the base sits at (1, 2, 0) turned 0.5 rad about z,
  - the swing joint frame is flipped (roll pi), so its axis points down in the base frame,
  - a fixed bracket link sits between the turret and the boom joint,
  - pitch axes are given along the local x axes, in frames with different orientations,
    one of them antiparallel,
  - the arm plane is offset sideways from the swing axis,
  - the stick's collision lives on a fixed child link, the bucket_tip hangs two fixed joints
    below the bucket, and the tip frame is turned by an arbitrary rotation,
  - joint and link names differ from the shipped robots, and one collision has no name.
-->
<robot name="generic_arm">
  <link name="world"/>
  <joint name="world_to_base" type="fixed">
    <parent link="world"/>
    <child link="base_link"/>
    <origin xyz="1 2 0" rpy="0 0 0.5"/>
  </joint>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.3"/>
      <mass value="500"/>
      <inertia ixx="50" ixy="0" ixz="0" iyy="80" iyz="0" izz="100"/>
    </inertial>
    <collision name="chassis"><origin xyz="-0.5 0 0.3"/><geometry><box size="2 1.4 0.6"/></geometry></collision>
  </link>

  <joint name="slew" type="revolute">
    <parent link="base_link"/>
    <child link="turret"/>
    <origin xyz="0 0 0.8" rpy="3.141592653589793 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="5000" velocity="0.8"/>
  </joint>
  <link name="turret">
    <inertial>
      <origin xyz="-0.3 0 -0.3"/>
      <mass value="200"/>
      <inertia ixx="10" ixy="0" ixz="0" iyy="10" iyz="0" izz="10"/>
    </inertial>
    <collision><origin xyz="-0.4 0 -0.3"/><geometry><cylinder radius="0.4" length="0.6"/></geometry></collision>
  </link>

  <joint name="turret_to_bracket" type="fixed">
    <parent link="turret"/>
    <child link="boom_bracket"/>
    <origin xyz="0.25 -0.15 -0.4" rpy="0 0 1.5707963267948966"/>
  </joint>
  <link name="boom_bracket">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="10"/>
      <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>
    </inertial>
  </link>

  <joint name="lift" type="revolute">
    <parent link="boom_bracket"/>
    <child link="arm1"/>
    <origin xyz="0.05 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="1.2" effort="8000" velocity="0.5"/>
  </joint>
  <link name="arm1">
    <inertial>
      <origin xyz="0 -1.1 0.15"/>
      <mass value="120"/>
      <inertia ixx="50" ixy="0" ixz="0" iyy="1" iyz="0" izz="50"/>
    </inertial>
    <collision name="arm1_body"><origin xyz="0 -1.2 0.15"/><geometry><box size="0.2 2.0 0.25"/></geometry></collision>
  </link>

  <joint name="dipper" type="revolute">
    <parent link="arm1"/>
    <child link="arm2"/>
    <origin xyz="0.05 -2.2 0.3" rpy="0 0 3.141592653589793"/>
    <axis xyz="-1 0 0"/>
    <limit lower="0.3" upper="2.6" effort="4000" velocity="0.6"/>
  </joint>
  <link name="arm2">
    <inertial>
      <origin xyz="0 0.6 0"/>
      <mass value="100"/>
      <inertia ixx="12" ixy="0" ixz="0" iyy="0.5" iyz="0" izz="12"/>
    </inertial>
  </link>
  <joint name="arm2_to_guard" type="fixed">
    <parent link="arm2"/>
    <child link="dipper_guard"/>
    <origin xyz="0 0.6 0" rpy="0 0 0"/>
  </joint>
  <link name="dipper_guard">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="20"/>
      <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>
    </inertial>
    <collision name="dipper_body"><origin xyz="0 0 0"/><geometry><box size="0.15 1.1 0.2"/></geometry></collision>
  </link>

  <joint name="curl" type="revolute">
    <parent link="arm2"/>
    <child link="scoop"/>
    <origin xyz="0 1.3 0.1" rpy="0 1.5707963267948966 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="1.5" effort="3000" velocity="1.0"/>
  </joint>
  <link name="scoop">
    <inertial>
      <origin xyz="0 0.3 0"/>
      <mass value="60"/>
      <inertia ixx="2" ixy="0" ixz="0" iyy="2" iyz="0" izz="2"/>
    </inertial>
    <collision><origin xyz="0 0.3 0"/><geometry><sphere radius="0.3"/></geometry></collision>
  </link>
  <joint name="scoop_to_adapter" type="fixed">
    <parent link="scoop"/>
    <child link="teeth_adapter"/>
    <origin xyz="0 0.4 0" rpy="0 0 0"/>
  </joint>
  <link name="teeth_adapter"/>
  <joint name="adapter_to_tip" type="fixed">
    <parent link="teeth_adapter"/>
    <child link="bucket_tip"/>
    <origin xyz="0.2 0.1 0" rpy="0.3 0.2 0.1"/>
  </joint>
  <link name="bucket_tip"/>
</robot>
