<?xml version="1.0"?>
<!--
  A 2-link planar arm for payloadctl, moving in the vertical x-z plane of its base (gravity along -z).

  Made-up but physical parameters (SI units): link lengths 0.4 m and 0.3 m, masses 2.0 kg and 1.5 kg with the
  centres of mass at mid-link; moments of inertia about the centres of mass as of thin tubes. Both joints turn
  about -y, so that a positive angle raises the link; q = 0 holds the arm horizontal along +x. The fixed joint
  "tool_joint" carries the massless link "tool" at the tip of link 2 (0.3 m along its x axis): the default payload
  point. Its closed-form M, C and g (Spong, Hutchinson and Vidyasagar, Robot Modeling and Control, sec. 7.4.1,
  with the payload added to link 2) are an independent check in tests/test_arms.py.
-->
<robot name="planar_2link">
  <link name="base"/>
  <link name="link1">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.0008" ixy="0" ixz="0" iyy="0.027" iyz="0" izz="0.027"/>
    </inertial>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0115" iyz="0" izz="0.0115"/>
    </inertial>
  </link>
  <link name="tool"/>
  <joint name="shoulder" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="60" velocity="10"/>
    <dynamics damping="0.05"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="30" velocity="10"/>
    <dynamics damping="0.03"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="link2"/>
    <child link="tool"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
  </joint>
</robot>
