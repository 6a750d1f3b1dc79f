<?xml version="1.0"?>
<!-- Broken XML: the boom link element is never closed. -->
<robot name="fixture_arm">
  <link name="base_link">
    <collision><geometry><box size="1 1 1"/></geometry></collision>
  </link>
  <link name="boom">
    <collision><geometry><box size="1 1 1"/></geometry></collision>
</robot>
