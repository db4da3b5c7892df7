<?xml version="1.0"?>
<robot name="r">
  <link name="base"/>
  <link name="arm"/>
  <joint name="shoulder" type="continuous">
    <parent link="bsae"/>
    <child link="arm"/>
  </joint>
</robot>
