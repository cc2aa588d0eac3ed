<?xml version="1.0"?>
<!-- Malformed on purpose (test_world.py): the chassis link's <visual> is never closed, so the
     XML does not parse. The world node must say so in one line and exit 1. -->
<robot name="broken">
  <link name="base_footprint"/>
  <joint name="base_footprint_joint" type="fixed">
    <parent link="base_footprint"/>
    <child link="base_link"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
  </joint>
  <link name="base_link">
    <visual>
      <geometry><box size="0.4 0.2 0.1"/></geometry>
  </link>
</robot>
