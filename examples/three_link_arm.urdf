<?xml version="1.0"?>
<!-- A small serial arm for the README's Python example: robokin.load("examples/three_link_arm.urdf", tool="tool0").
     A base yaw joint, a shoulder and an elbow pitching about y, and a fixed tool frame 0.1 m past the elbow. -->
<robot name="three_link_arm">
  <link name="base_link"/>
  <link name="shoulder_link"/>
  <link name="upper_arm_link"/>
  <link name="forearm_link"/>
  <link name="tool0"/>

  <joint name="base_yaw" type="revolute">
    <parent link="base_link"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="10" velocity="2.0"/>
  </joint>

  <joint name="shoulder_pitch" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5708" upper="1.5708" effort="10" velocity="2.0"/>
  </joint>

  <joint name="elbow_pitch" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="10" velocity="2.0"/>
  </joint>

  <joint name="tool_joint" type="fixed">
    <parent link="forearm_link"/>
    <child link="tool0"/>
    <origin xyz="0 0 0.15" rpy="0 0 0"/>
  </joint>
</robot>
