<?xml version="1.0"?>
<!--
  One BH-4 finger (IMECE2007-41683; the index finger of handplan's built-in hand) as a URDF chain,
  for the peer benchmark against the `k` crate.

  joint1: theta1, revolute about z at the origin (abduction).
  joint2: theta2, revolute about -y at the origin: link 2 lies along +x at q2 = 0 and a positive
          q2 raises it, so q2 = theta2 (the link points along +z at theta2 = pi/2).
  joint3: theta3, about the same axis, a2 along link 2's x axis.
  joint4: theta4 = 2/3 theta3 (mimic), a3 along link 3's x axis.
  tip_joint: fixed, a4 along link 4's x axis: the semi-ball centre O4.
  Limits are the paper's joint ranges (rad).
-->
<robot name="bh4_finger">
  <link name="base"/>
  <link name="link1"/>
  <link name="link2"/>
  <link name="link3"/>
  <link name="link4"/>
  <link name="tip"/>

  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.47" upper="0.47" effort="1" velocity="1"/>
  </joint>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="1.3748" upper="3.1808" effort="1" velocity="1"/>
  </joint>

  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.054 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.174" upper="1.709" effort="1" velocity="1"/>
  </joint>

  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.0384 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.227" upper="1.618" effort="1" velocity="1"/>
    <mimic joint="joint3" multiplier="0.6666666666666666" offset="0"/>
  </joint>

  <joint name="tip_joint" type="fixed">
    <parent link="link4"/>
    <child link="tip"/>
    <origin xyz="0.0267 0 0" rpy="0 0 0"/>
  </joint>
</robot>
