<?xml version="1.0"?>
<!--
  Franka Emika Panda arm (7 revolute joints), kinematics plus primitive geometry (no
  meshes), written from the published Panda kinematics (Franka's modified-DH table, as laid out in franka_description):
    d1 = 0.333, d3 = 0.316, a4 = 0.0825, a5 = -0.0825, d5 = 0.384, a7 = 0.088, d_flange = 0.107.
  Joint limits are the published position limits. The world (robot base) frame is panda_link0.
  tool0 is the flange frame (= panda_link8; z axis = flange normal); panda_hand is the
  flange turned by -pi/4 about z, as Franka mounts its hand.
  A good home is the Franka "ready" pose [0, -pi/4, 0, -3pi/4, 0, pi/2, pi/4].
  Inertias are nominal (the servo is kinematic; Pinocchio only needs them to be valid).

  Geometry (SPEC 6: <collision> is the robot's shape for collision checks, <visual> draws it; here
  both are the same primitives). The cylinders follow the capsules of franka_description's
  self-collision model (panda_arm.xacro, "*_sc" links: radius 0.06 m for links 1-5, 0.05 m for
  link 6, 0.04 m for link 7, a 0.025 m strut on link 5, same placements in the same link
  frames), each capsule drawn as its bounding cylinder (radius r, length = the capsule's
  cylinder plus both end caps, 2r); link 3's reaches up to its joint frame (the elbow shell
  around joint 3's axis) and link 7's ends at the flange (z = 0.107 m); the base (link0) is
  a cylinder Ø 0.15 m plus a box for the rear connector housing, after Franka's Panda
  datasheet dimension drawing (approximate, within about 1 cm). No hand: the tool is the product's (camera box, SPEC 6).
-->
<robot name="panda">
  <material name="franka_white"><color rgba="0.92 0.92 0.92 1"/></material>
  <link name="panda_link0">
    <inertial><mass value="2.9"/><origin xyz="0 0 0.05"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0 0.065" rpy="0 0 0"/><geometry><cylinder radius="0.075" length="0.13"/></geometry><material name="franka_white"/></visual>
    <visual><origin xyz="-0.09 0 0.05" rpy="0 0 0"/><geometry><box size="0.1 0.12 0.1"/></geometry><material name="franka_white"/></visual>
    <collision><origin xyz="0 0 0.065" rpy="0 0 0"/><geometry><cylinder radius="0.075" length="0.13"/></geometry></collision>
    <collision><origin xyz="-0.09 0 0.05" rpy="0 0 0"/><geometry><box size="0.1 0.12 0.1"/></geometry></collision>
  </link>
  <link name="panda_link1">
    <inertial><mass value="2.7"/><origin xyz="0 -0.03 -0.1"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0 -0.1915" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.403"/></geometry><material name="franka_white"/></visual>
    <collision><origin xyz="0 0 -0.1915" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.403"/></geometry></collision>
  </link>
  <link name="panda_link2">
    <inertial><mass value="2.7"/><origin xyz="0 -0.07 0.03"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.24"/></geometry><material name="franka_white"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.24"/></geometry></collision>
  </link>
  <link name="panda_link3">
    <inertial><mass value="2.4"/><origin xyz="0.04 0.02 -0.04"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0 -0.13" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.3"/></geometry><material name="franka_white"/></visual>
    <collision><origin xyz="0 0 -0.13" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.3"/></geometry></collision>
  </link>
  <link name="panda_link4">
    <inertial><mass value="2.4"/><origin xyz="-0.04 0.05 0.03"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.24"/></geometry><material name="franka_white"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.24"/></geometry></collision>
  </link>
  <link name="panda_link5">
    <inertial><mass value="2.6"/><origin xyz="0 0.04 -0.1"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0 -0.26" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.22"/></geometry><material name="franka_white"/></visual>
    <visual><origin xyz="0 0.08 -0.13" rpy="0 0 0"/><geometry><cylinder radius="0.025" length="0.19"/></geometry><material name="franka_white"/></visual>
    <collision><origin xyz="0 0 -0.26" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.22"/></geometry></collision>
    <collision><origin xyz="0 0.08 -0.13" rpy="0 0 0"/><geometry><cylinder radius="0.025" length="0.19"/></geometry></collision>
  </link>
  <link name="panda_link6">
    <inertial><mass value="1.5"/><origin xyz="0.05 -0.01 0.01"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.005"/></inertial>
    <visual><origin xyz="0 0 -0.03" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.18"/></geometry><material name="franka_white"/></visual>
    <collision><origin xyz="0 0 -0.03" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.18"/></geometry></collision>
  </link>
  <link name="panda_link7">
    <inertial><mass value="0.5"/><origin xyz="0 0 0.08"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial>
    <visual><origin xyz="0 0 0.0135" rpy="0 0 0"/><geometry><cylinder radius="0.04" length="0.187"/></geometry><material name="franka_white"/></visual>
    <collision><origin xyz="0 0 0.0135" rpy="0 0 0"/><geometry><cylinder radius="0.04" length="0.187"/></geometry></collision>
  </link>
  <link name="panda_link8"/>
  <link name="tool0"/>
  <link name="panda_hand"/>

  <joint name="panda_joint1" type="revolute">
    <parent link="panda_link0"/><child link="panda_link1"/>
    <origin xyz="0 0 0.333" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/>
  </joint>
  <joint name="panda_joint2" type="revolute">
    <parent link="panda_link1"/><child link="panda_link2"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7628" upper="1.7628" effort="87" velocity="2.175"/>
  </joint>
  <joint name="panda_joint3" type="revolute">
    <parent link="panda_link2"/><child link="panda_link3"/>
    <origin xyz="0 -0.316 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/>
  </joint>
  <joint name="panda_joint4" type="revolute">
    <parent link="panda_link3"/><child link="panda_link4"/>
    <origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0718" upper="-0.0698" effort="87" velocity="2.175"/>
  </joint>
  <joint name="panda_joint5" type="revolute">
    <parent link="panda_link4"/><child link="panda_link5"/>
    <origin xyz="-0.0825 0.384 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="12" velocity="2.61"/>
  </joint>
  <joint name="panda_joint6" type="revolute">
    <parent link="panda_link5"/><child link="panda_link6"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.0175" upper="3.7525" effort="12" velocity="2.61"/>
  </joint>
  <joint name="panda_joint7" type="revolute">
    <parent link="panda_link6"/><child link="panda_link7"/>
    <origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="12" velocity="2.61"/>
  </joint>
  <joint name="panda_joint8" type="fixed">
    <parent link="panda_link7"/><child link="panda_link8"/>
    <origin xyz="0 0 0.107" rpy="0 0 0"/>
  </joint>
  <joint name="panda_flange_tool0" type="fixed">
    <parent link="panda_link8"/><child link="tool0"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="panda_hand_joint" type="fixed">
    <parent link="panda_link8"/><child link="panda_hand"/>
    <origin xyz="0 0 0" rpy="0 0 -0.7853981633974483"/>
  </joint>
</robot>
