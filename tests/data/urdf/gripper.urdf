<?xml version="1.0" encoding="utf-8"?>
<!-- A parallel gripper on a wrist: one actuated finger, the other and a linkage mimic it. -->
<robot name="gripper">
  <link name="hand"/>
  <joint name="wrist_roll" type="continuous">
    <parent link="hand"/>
    <child link="palm"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="palm"/>
  <joint name="finger_joint1" type="prismatic">
    <parent link="palm"/>
    <child link="leftfinger"/>
    <origin rpy="0 0 0" xyz="0 0 0.0584"/>
    <axis xyz="0 1 0"/>
    <limit effort="100" lower="0.0" upper="0.04" velocity="0.2"/>
  </joint>
  <link name="leftfinger"/>
  <joint name="finger_joint2" type="prismatic">
    <parent link="palm"/>
    <child link="rightfinger"/>
    <origin rpy="0 0 0" xyz="0 0 0.0584"/>
    <axis xyz="0 -1 0"/>
    <limit effort="100" lower="0.0" upper="0.04" velocity="0.2"/>
    <mimic joint="finger_joint1"/>
  </joint>
  <link name="rightfinger"/>
  <joint name="knuckle" type="revolute">
    <parent link="leftfinger"/>
    <child link="left_tip"/>
    <origin rpy="0 0 0" xyz="0 0.01 0.03"/>
    <axis xyz="1 0 0"/>
    <limit effort="10" lower="-0.5" upper="1.5" velocity="2"/>
    <mimic joint="finger_joint1" multiplier="12.5" offset="0.1"/>
  </joint>
  <link name="left_tip"/>
</robot>
