<?xml version="1.0"?>
<!-- Found by fuzzing: urdfdom accepts a joint whose child is its parent; the link then hangs off
     the tree and would be left out without a word. -->
<robot name="r">
  <link name="base"/>
  <link name="upper_arm"/>
  <link name="forearm"/>
  <joint name="shoulder" type="continuous">
    <parent link="base"/>
    <child link="upper_arm"/>
  </joint>
  <joint name="elbow" type="continuous">
    <parent link="forearm"/>
    <child link="forearm"/>
  </joint>
</robot>
