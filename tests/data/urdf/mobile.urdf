<?xml version="1.0"?>
<!-- A differential-drive base with a prismatic lift, the way mobile manipulators are described:
     base_footprint on the floor, continuous wheels with an oblique caster, a lift mast. -->
<robot name="mobile_lift">
  <link name="base_footprint"/>
  <joint name="base_joint" type="fixed">
    <parent link="base_footprint"/>
    <child link="base_link"/>
    <origin xyz="0 0 0.0975" rpy="0 0 0"/>
  </joint>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="20"/>
      <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>
    </inertial>
  </link>
  <joint name="wheel_left_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_left_link"/>
    <origin xyz="0 0.2 -0.025" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="wheel_left_link"/>
  <joint name="wheel_right_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_right_link"/>
    <origin xyz="0 -0.2 -0.025" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="wheel_right_link"/>
  <joint name="caster_swivel" type="continuous">
    <parent link="base_link"/>
    <child link="caster_fork"/>
    <origin xyz="-0.25 0 -0.03" rpy="0 0.05 0"/>
    <axis xyz="0 0.0523 0.9986"/>
  </joint>
  <link name="caster_fork"/>
  <joint name="lift_joint" type="prismatic">
    <parent link="base_link"/>
    <child link="lift_link"/>
    <origin xyz="0.1 0 0.3" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0.85" effort="500" velocity="0.2"/>
  </joint>
  <link name="lift_link"/>
  <joint name="head_pan" type="revolute">
    <parent link="lift_link"/>
    <child link="head_link"/>
    <origin xyz="0.05 0 0.12" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="10" velocity="2"/>
  </joint>
  <link name="head_link"/>
  <joint name="camera_joint" type="fixed">
    <parent link="head_link"/>
    <child link="camera_link"/>
    <origin xyz="0.08 0 0.05" rpy="0 0.3 0"/>
  </joint>
  <link name="camera_link"/>
</robot>
