<?xml version="1.0"?>
<!--
  Unimation PUMA 560 for payloadctl: kinematics and link inertial parameters of
    B. Armstrong, O. Khatib and J. Burdick, "The explicit dynamic model and inertial parameters of the PUMA 560
    arm", Proc. IEEE Int. Conf. Robotics and Automation, 1986, pp. 510-518,
  in their modified Denavit-Hartenberg convention, as tabulated in P. Corke's Robotics Toolbox model
  "puma560akb" (alpha_{i-1}, a_{i-1}, d_i; masses; centres of mass r_i and principal inertias about them in link
  frame i). SI units.

  Modified DH row i gives joint i the URDF origin xyz = (a_{i-1}, -d_i sin alpha_{i-1}, d_i cos alpha_{i-1}),
  rpy = (alpha_{i-1}, 0, 0) and axis z; URDF link i is DH frame i, so r_i and I_i are used as they are:

    i  alpha_{i-1}  a_{i-1} (m)  d_i (m)   mass (kg)  r_i (m)                  Ixx, Iyy, Izz (kg m^2)
    1   0            0            0        0          (0, 0, 0)                 -, -, 0.35
    2  -pi/2         0            0.2435   17.4       (0.068, 0.006, -0.016)    0.13, 0.524, 0.539
    3   0            0.4318      -0.0934   4.8        (0, -0.070, 0.014)        0.066, 0.0125, 0.066
    4   pi/2        -0.0203       0.4331   0.82       (0, 0, -0.019)            1.8e-3, 1.8e-3, 1.3e-3
    5  -pi/2         0            0        0.34       (0, 0, 0)                 0.3e-3, 0.3e-3, 0.4e-3
    6   pi/2         0            0        0.09       (0, 0, 0.032)             0.15e-3, 0.15e-3, 0.04e-3

  Choices of payloadctl, not from the paper:
  - link 1: only its moment about joint 1 (Izz = 0.35) is published, and only it enters the dynamics (link 1 turns
    about the fixed z axis only); Ixx = Iyy = 0.2 kg m^2 are set so that the inertia is positive definite.
  - the motor rotor inertias (armature, Jm G^2) and friction are not in this file (URDF has no armature field;
    AKB's viscous friction is unknown): damping is zero.
  - effort limits: the maximum joint torques commonly quoted for the PUMA 560 (97.6, 186.4, 89.4, 24.2, 20.1,
    21.3 N m, attributed to AKB 1986 Table 7; not checked against the paper). Position limits +-pi are
    placeholders (AKB's zero angles differ from Unimation's).
  - "tool0": a massless flange frame 0.05 m along z of link 6, the default payload point.
-->
<robot name="puma560">
  <link name="base_link"/>
  <link name="link1">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0.2" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.35"/>
    </inertial>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0.068 0.006 -0.016" rpy="0 0 0"/>
      <mass value="17.4"/>
      <inertia ixx="0.13" ixy="0" ixz="0" iyy="0.524" iyz="0" izz="0.539"/>
    </inertial>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="0 -0.070 0.014" rpy="0 0 0"/>
      <mass value="4.8"/>
      <inertia ixx="0.066" ixy="0" ixz="0" iyy="0.0125" iyz="0" izz="0.066"/>
    </inertial>
  </link>
  <link name="link4">
    <inertial>
      <origin xyz="0 0 -0.019" rpy="0 0 0"/>
      <mass value="0.82"/>
      <inertia ixx="1.8e-3" ixy="0" ixz="0" iyy="1.8e-3" iyz="0" izz="1.3e-3"/>
    </inertial>
  </link>
  <link name="link5">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.34"/>
      <inertia ixx="0.3e-3" ixy="0" ixz="0" iyy="0.3e-3" iyz="0" izz="0.4e-3"/>
    </inertial>
  </link>
  <link name="link6">
    <inertial>
      <origin xyz="0 0 0.032" rpy="0 0 0"/>
      <mass value="0.09"/>
      <inertia ixx="0.15e-3" ixy="0" ixz="0" iyy="0.15e-3" iyz="0" izz="0.04e-3"/>
    </inertial>
  </link>
  <link name="tool0"/>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="97.6" velocity="8"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0.2435 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="186.4" velocity="10"/>
  </joint>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.4318 0 -0.0934" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="89.4" velocity="10"/>
  </joint>
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="-0.0203 -0.4331 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="24.2" velocity="5"/>
  </joint>
  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="20.1" velocity="5"/>
  </joint>
  <joint name="joint6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="21.3" velocity="5"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="link6"/>
    <child link="tool0"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
  </joint>
</robot>
