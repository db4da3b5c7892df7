<?xml version="1.0"?>
<robot name="r">
  <link name="base"/>
  <link name="arm"/>
  <joint name="shoulder">
    <parent link="base"/>
    <child link="arm"/>
  </joint>
</robot>
