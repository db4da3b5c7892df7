<?xml version="1.0"?>
<robot name="r">
  <link name="base"/>
  <link name="a"/>
  <link name="b"/>
  <joint name="j1" type="prismatic">
    <parent link="base"/>
    <child link="a"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="1" velocity="1"/>
  </joint>
  <joint name="j2" type="prismatic">
    <parent link="base"/>
    <child link="b"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.04" effort="1" velocity="1"/>
    <mimic joint="finger_joint1"/>
  </joint>
</robot>
