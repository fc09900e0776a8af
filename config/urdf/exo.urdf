<?xml version="1.0"?>
<!--
  exo-stack planar model of the ExoMotus-X2 hip-knee exoskeleton (WECC spec §7, Table II; CORC geometry defaults).

  Conventions (WECC spec §1.4): the sagittal plane is this file's XY plane, x forward, y up, joint axes along z
  (z points to the subject's right), angles counter-clockwise positive seen from the right: hip flexion +,
  knee flexion -. The root link is the backpack, its frame on the hip axis; the planar floating base
  (x0, y0, theta0) is added by the loader (pinocchio: prismatic x, prismatic y, revolute z), gravity along -y.

  Table II segments are kept as separate links joined by fixed joints (pinocchio merges them into the thigh and
  shank bodies). Per-subject link lengths: the fixed joints "<leg>_thigh_length" (hip to knee, default 0.39 m)
  and "<leg>_shank_length" (knee to ankle, default 0.40 m) carry the length; the segments distal on a link hang
  from those mounts, so a loader that edits those two origins rescales the leg consistently.
  Not in the paper: CoM positions (CORC defaults) and the backpack CoM (0.25 m up the trunk, 0.10 m behind the
  hip axis: a guess, see spec §7).
-->
<robot name="exo_x2_planar">
  <link name="backpack">
    <inertial>
      <origin xyz="-0.10 0.25 0" rpy="0 0 0"/>
      <mass value="10.3"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.201"/>
    </inertial>
  </link>


  <!-- Left leg -->
  <joint name="left_hip" type="revolute">
    <parent link="backpack"/><child link="left_upper_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.698" upper="2.094" effort="80" velocity="3.2"/>
  </joint>
  <link name="left_upper_thigh">
    <inertial><origin xyz="0 -0.0811 0"/><mass value="0.7"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="0.002197"/></inertial>
  </link>
  <joint name="left_thigh_length" type="fixed">
    <parent link="left_upper_thigh"/><child link="left_knee_mount"/>
    <origin xyz="0 -0.39 0" rpy="0 0 0"/>
  </joint>
  <link name="left_knee_mount"/>
  <joint name="left_lower_thigh_fix" type="fixed">
    <parent link="left_knee_mount"/><child link="left_lower_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="left_lower_thigh">
    <inertial><origin xyz="0 0.05564 0"/><mass value="2.14"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="0.005901"/></inertial>
  </link>
  <joint name="left_knee" type="revolute">
    <parent link="left_knee_mount"/><child link="left_upper_shank"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.094" upper="0.0" effort="80" velocity="3.2"/>
  </joint>
  <link name="left_upper_shank">
    <inertial><origin xyz="0 -0.0908 0"/><mass value="0.64"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="0.002346"/></inertial>
  </link>
  <joint name="left_shank_length" type="fixed">
    <parent link="left_upper_shank"/><child link="left_ankle"/>
    <origin xyz="0 -0.40 0" rpy="0 0 0"/>
  </joint>
  <link name="left_ankle"/>
  <joint name="left_lower_shank_fix" type="fixed">
    <parent link="left_ankle"/><child link="left_lower_shank"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="left_lower_shank">
    <inertial><origin xyz="0 0.0562 0"/><mass value="0.47"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="0.0007941"/></inertial>
  </link>
  <joint name="left_foot_fix" type="fixed">
    <parent link="left_ankle"/><child link="left_foot"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="left_foot">
    <inertial><origin xyz="0 -0.08834 0"/><mass value="1.25"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="0.004441"/></inertial>
  </link>

  <!-- Right leg -->
  <joint name="right_hip" type="revolute">
    <parent link="backpack"/><child link="right_upper_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.698" upper="2.094" effort="80" velocity="3.2"/>
  </joint>
  <link name="right_upper_thigh">
    <inertial><origin xyz="0 -0.0811 0"/><mass value="0.7"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="0.002197"/></inertial>
  </link>
  <joint name="right_thigh_length" type="fixed">
    <parent link="right_upper_thigh"/><child link="right_knee_mount"/>
    <origin xyz="0 -0.39 0" rpy="0 0 0"/>
  </joint>
  <link name="right_knee_mount"/>
  <joint name="right_lower_thigh_fix" type="fixed">
    <parent link="right_knee_mount"/><child link="right_lower_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="right_lower_thigh">
    <inertial><origin xyz="0 0.05564 0"/><mass value="2.14"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="0.005901"/></inertial>
  </link>
  <joint name="right_knee" type="revolute">
    <parent link="right_knee_mount"/><child link="right_upper_shank"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.094" upper="0.0" effort="80" velocity="3.2"/>
  </joint>
  <link name="right_upper_shank">
    <inertial><origin xyz="0 -0.0908 0"/><mass value="0.64"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="0.002346"/></inertial>
  </link>
  <joint name="right_shank_length" type="fixed">
    <parent link="right_upper_shank"/><child link="right_ankle"/>
    <origin xyz="0 -0.40 0" rpy="0 0 0"/>
  </joint>
  <link name="right_ankle"/>
  <joint name="right_lower_shank_fix" type="fixed">
    <parent link="right_ankle"/><child link="right_lower_shank"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="right_lower_shank">
    <inertial><origin xyz="0 0.0562 0"/><mass value="0.47"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="0.0007941"/></inertial>
  </link>
  <joint name="right_foot_fix" type="fixed">
    <parent link="right_ankle"/><child link="right_foot"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="right_foot">
    <inertial><origin xyz="0 -0.08834 0"/><mass value="1.25"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="0.004441"/></inertial>
  </link>
</robot>
