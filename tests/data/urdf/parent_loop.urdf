<?xml version="1.0"?>
<!-- A link that is its own parent, off the root's tree: urdfdom accepts it (its root search only
     needs one parentless link), and a walk up the link's parents never ends (found by fuzz_urdf). -->
<robot name="parent_loop">
  <link name="base_link"/>
  <link name="turret"/>
  <link name="orphan"/>
  <joint name="mount" type="fixed">
    <parent link="base_link"/>
    <child link="turret"/>
  </joint>
  <joint name="loop" type="fixed">
    <parent link="orphan"/>
    <child link="orphan"/>
  </joint>
</robot>
