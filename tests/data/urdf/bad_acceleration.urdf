<?xml version="1.0"?>
<!-- The boom acceleration limit is not a positive number. -->
<robot name="fixture_arm">
  <link name="base_link">
    <collision name="base"><origin xyz="0 0 0.25"/><geometry><box size="2 1.5 0.5"/></geometry></collision>
  </link>
  <joint name="swing" type="revolute">
    <parent link="base_link"/>
    <child link="upper_structure"/>
    <origin xyz="0 0 0.5" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="1000" velocity="0.9"/>
  </joint>
  <link name="upper_structure">
    <collision name="house"><origin xyz="-0.5 0 0.4"/><geometry><box size="1 1.2 0.8"/></geometry></collision>
  </link>
  <joint name="boom" type="revolute">
    <parent link="upper_structure"/>
    <child link="boom"/>
    <origin xyz="0.1 0 0.5" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.3" upper="1.0" effort="1000" velocity="0.5" acceleration="-0.4"/>
  </joint>
  <link name="boom">
    <collision name="boom_body"><origin xyz="1 0 0"/><geometry><box size="1.8 0.3 0.3"/></geometry></collision>
  </link>
  <joint name="stick" type="revolute">
    <parent link="boom"/>
    <child link="stick"/>
    <origin xyz="2 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.7" upper="2.5" effort="1000" velocity="0.6"/>
  </joint>
  <link name="stick">
    <collision name="stick_body">
      <origin xyz="0.6 0 0"/>
      <geometry><box size="1.2 0.2 0.2"/></geometry>
    </collision>
  </link>
  <joint name="bucket" type="revolute">
    <parent link="stick"/>
    <child link="bucket"/>
    <origin xyz="1.2 0 0" rpy="0 1.5707963267948966 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.2" upper="1.4" effort="1000" velocity="0.9"/>
  </joint>
  <link name="bucket">
    <collision name="bucket_shell"><origin xyz="0.3 0 0.2"/><geometry><box size="0.5 0.4 0.3"/></geometry></collision>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="bucket"/>
    <child link="bucket_tip"/>
    <origin xyz="0.6 0 0" rpy="0 3.141592653589793 0"/>
  </joint>
  <link name="bucket_tip"/>
</robot>
