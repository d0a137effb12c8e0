<?xml version="1.0"?>
<!--
  UR5, kinematics plus primitive geometry (no meshes), written from the published Universal Robots UR5
  parameters as laid out by ROS-Industrial's ur_description (ur5.urdf.xacro):
    DH: d1 = 0.089159, a2 = -0.425, a3 = -0.39225, d4 = 0.10915, d5 = 0.09465, d6 = 0.0823
    (d4 = shoulder offset 0.13585 - elbow offset 0.1197 + wrist_1 offset 0.093).
  Joint angles equal the DH / controller joint angles. The world (robot base) frame is
  base_link; "base" is the controller's base frame (base_link turned by pi about z).
  tool0 is the flange frame: its z axis is the flange normal.
  Joint limits: +-2*pi for every joint except the elbow, +-pi.
  Inertias are nominal (the servo is kinematic; Pinocchio only needs them to be valid).

  Geometry (SPEC 6: <collision> is the robot's shape for collision checks, <visual> draws it; here
  both are the same primitives). Cylinders close to the UR5's outer dimensions, rounded to 5 mm:
  base Ø 0.149 m (Universal Robots' UR5 technical specifications: footprint Ø 149 mm), base,
  shoulder and elbow joint housings Ø 0.12 m (Size-3 joints), upper-arm tube Ø 0.09 m and
  forearm tube Ø 0.08 m, wrist housings Ø 0.09 m (Size-1 joints), tool flange Ø 0.063 m
  (UR's tool flange drawing, ISO 9409-1-50-4-M6); tube lengths fill the link lengths of the
  kinematics above between the housings, the housing widths follow the outer shells of
  ur_description's UR5 meshes (approximate, within about 1 cm). Every cylinder's axis is the
  link's z axis, or its y axis (rpy = pi/2 0 0) for the housings around y joints.
-->
<robot name="ur5">
  <material name="ur_grey"><color rgba="0.72 0.74 0.78 1"/></material>
  <link name="base_link">
    <inertial><mass value="4.0"/><origin xyz="0 0 0"/>
      <inertia ixx="0.00443" ixy="0" ixz="0" iyy="0.00443" iyz="0" izz="0.0072"/></inertial>
    <visual><origin xyz="0 0 0.043" rpy="0 0 0"/><geometry><cylinder radius="0.075" length="0.086"/></geometry><material name="ur_grey"/></visual>
    <collision><origin xyz="0 0 0.043" rpy="0 0 0"/><geometry><cylinder radius="0.075" length="0.086"/></geometry></collision>
  </link>
  <link name="shoulder_link">
    <inertial><mass value="3.7"/><origin xyz="0 0 0"/>
      <inertia ixx="0.0103" ixy="0" ixz="0" iyy="0.0103" iyz="0" izz="0.00666"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.12"/></geometry><material name="ur_grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.12"/></geometry></collision>
  </link>
  <link name="upper_arm_link">
    <inertial><mass value="8.393"/><origin xyz="0 0 0.28"/>
      <inertia ixx="0.2269" ixy="0" ixz="0" iyy="0.2269" iyz="0" izz="0.0151"/></inertial>
    <visual><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.06" length="0.16"/></geometry><material name="ur_grey"/></visual>
    <visual><origin xyz="0 0 0.2125" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.33"/></geometry><material name="ur_grey"/></visual>
    <visual><origin xyz="0 0 0.425" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.06" length="0.12"/></geometry><material name="ur_grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.06" length="0.16"/></geometry></collision>
    <collision><origin xyz="0 0 0.2125" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.33"/></geometry></collision>
    <collision><origin xyz="0 0 0.425" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.06" length="0.12"/></geometry></collision>
  </link>
  <link name="forearm_link">
    <inertial><mass value="2.275"/><origin xyz="0 0 0.25"/>
      <inertia ixx="0.0494" ixy="0" ixz="0" iyy="0.0494" iyz="0" izz="0.0041"/></inertial>
    <visual><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.05" length="0.13"/></geometry><material name="ur_grey"/></visual>
    <visual><origin xyz="0 0 0.2" rpy="0 0 0"/><geometry><cylinder radius="0.04" length="0.32"/></geometry><material name="ur_grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.05" length="0.13"/></geometry></collision>
    <collision><origin xyz="0 0 0.2" rpy="0 0 0"/><geometry><cylinder radius="0.04" length="0.32"/></geometry></collision>
  </link>
  <link name="wrist_1_link">
    <inertial><mass value="1.219"/><origin xyz="0 0 0"/>
      <inertia ixx="0.0021" ixy="0" ixz="0" iyy="0.0021" iyz="0" izz="0.0022"/></inertial>
    <visual><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.045" length="0.1"/></geometry><material name="ur_grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.045" length="0.1"/></geometry></collision>
  </link>
  <link name="wrist_2_link">
    <inertial><mass value="1.219"/><origin xyz="0 0 0"/>
      <inertia ixx="0.0021" ixy="0" ixz="0" iyy="0.0021" iyz="0" izz="0.0022"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.11"/></geometry><material name="ur_grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.11"/></geometry></collision>
  </link>
  <link name="wrist_3_link">
    <inertial><mass value="0.1879"/><origin xyz="0 0 0"/>
      <inertia ixx="0.00008" ixy="0" ixz="0" iyy="0.00008" iyz="0" izz="0.00013"/></inertial>
    <visual><origin xyz="0 0.0125 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.045" length="0.115"/></geometry><material name="ur_grey"/></visual>
    <visual><origin xyz="0 0.07615 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.0315" length="0.0123"/></geometry><material name="ur_grey"/></visual>
    <collision><origin xyz="0 0.0125 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.045" length="0.115"/></geometry></collision>
    <collision><origin xyz="0 0.07615 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.0315" length="0.0123"/></geometry></collision>
  </link>
  <link name="base"/>
  <link name="ee_link"/>
  <link name="tool0"/>

  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/><child link="shoulder_link"/>
    <origin xyz="0 0 0.089159" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150.0" velocity="3.15"/>
  </joint>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/><child link="upper_arm_link"/>
    <origin xyz="0 0.13585 0" rpy="0 1.5707963267948966 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150.0" velocity="3.15"/>
  </joint>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/><child link="forearm_link"/>
    <origin xyz="0 -0.1197 0.425" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="150.0" velocity="3.15"/>
  </joint>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/><child link="wrist_1_link"/>
    <origin xyz="0 0 0.39225" rpy="0 1.5707963267948966 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28.0" velocity="3.2"/>
  </joint>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/><child link="wrist_2_link"/>
    <origin xyz="0 0.093 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28.0" velocity="3.2"/>
  </joint>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/><child link="wrist_3_link"/>
    <origin xyz="0 0 0.09465" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28.0" velocity="3.2"/>
  </joint>
  <joint name="base_link-base_fixed_joint" type="fixed">
    <parent link="base_link"/><child link="base"/>
    <origin xyz="0 0 0" rpy="0 0 3.141592653589793"/>
  </joint>
  <joint name="ee_fixed_joint" type="fixed">
    <parent link="wrist_3_link"/><child link="ee_link"/>
    <origin xyz="0 0.0823 0" rpy="0 0 1.5707963267948966"/>
  </joint>
  <joint name="wrist_3_link-tool0_fixed_joint" type="fixed">
    <parent link="wrist_3_link"/><child link="tool0"/>
    <origin xyz="0 0.0823 0" rpy="-1.5707963267948966 0 0"/>
  </joint>
</robot>
