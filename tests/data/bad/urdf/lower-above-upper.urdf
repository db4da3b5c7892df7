<?xml version="1.0"?>
<robot name="r">
  <link name="base"/>
  <link name="arm"/>
  <joint name="lift" type="prismatic">
    <parent link="base"/>
    <child link="arm"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.5" upper="0.1" effort="1" velocity="1"/>
  </joint>
</robot>
