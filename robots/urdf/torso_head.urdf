<?xml version="1.0"?>
<!-- Torso with a FLIR PTU-E46 pan-tilt head carrying a Kinect1, for segicp-dsr (see notes/layout.md).
     torso_base is on the floor (REP-103: x forward, y left, z up). arm_mount is where iiwa_link_0 goes.
     head_pan turns about +z; head_tilt turns about -y so that NEGATIVE tilt looks down (PTU limits
     -0.82..+0.52 rad). Kinect1 optical frames (x right, y down, z forward): the IR (depth) camera, the RGB
     camera 0.025 m and the projector 0.075 m from it, both towards the device's right (-y of kinect1, +x of
     the optical frames), as on the real bar (projector, RGB, IR from the viewer's left). -->
<robot name="torso_head">
  <material name="torso_grey"><color rgba="0.35 0.36 0.38 1.0"/></material>
  <material name="mount_dark"><color rgba="0.2 0.2 0.2 1.0"/></material>
  <material name="ptu_black"><color rgba="0.08 0.08 0.08 1.0"/></material>
  <material name="kinect_black"><color rgba="0.05 0.05 0.05 1.0"/></material>
  <link name="torso_base">
    <inertial>
      <origin xyz="0.0000 0.0000 0.0400" rpy="0 0 0"/>
      <mass value="30.0"/>
      <inertia ixx="0.91600" ixy="0" ixz="0" iyy="0.64100" iyz="0" izz="1.52500"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <geometry><box size="0.5 0.6 0.08"/></geometry>
      <material name="torso_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <geometry><box size="0.5 0.6 0.08"/></geometry>
    </collision>
  </link>
  <link name="torso_column">
    <inertial>
      <origin xyz="0.0000 -0.0250 0.4300" rpy="0 0 0"/>
      <mass value="40.0"/>
      <inertia ixx="2.46667" ixy="0" ixz="0" iyy="1.93333" iyz="0" izz="1.13333"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.025 0.43" rpy="0 0 0"/>
      <geometry><box size="0.3 0.5 0.7"/></geometry>
      <material name="torso_grey"/>
    </visual>
    <collision>
      <origin xyz="0 -0.025 0.43" rpy="0 0 0"/>
      <geometry><box size="0.3 0.5 0.7"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0.10 1.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.52"/></geometry>
      <material name="mount_dark"/>
    </visual>
    <collision>
      <origin xyz="0 0.10 1.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.52"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0.10 1.325" rpy="0 0 0"/>
      <geometry><box size="0.08 0.08 0.05"/></geometry>
      <material name="ptu_black"/>
    </visual>
    <collision>
      <origin xyz="0 0.10 1.325" rpy="0 0 0"/>
      <geometry><box size="0.08 0.08 0.05"/></geometry>
    </collision>
  </link>
  <link name="arm_mount">
    <visual>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <geometry><box size="0.26 0.26 0.02"/></geometry>
      <material name="mount_dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <geometry><box size="0.26 0.26 0.02"/></geometry>
    </collision>
  </link>
  <link name="head_pan_link">
    <inertial>
      <origin xyz="0.0000 0.0000 0.0350" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.00065" ixy="0" ixz="0" iyy="0.00065" iyz="0" izz="0.00065"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <geometry><box size="0.07 0.07 0.05"/></geometry>
      <material name="ptu_black"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <geometry><box size="0.07 0.07 0.05"/></geometry>
    </collision>
  </link>
  <link name="head_tilt_link">
    <inertial>
      <origin xyz="0.0000 0.0000 0.0100" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.00049" ixy="0" ixz="0" iyy="0.00013" iyz="0" izz="0.00060"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <geometry><box size="0.06 0.12 0.01"/></geometry>
      <material name="ptu_black"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <geometry><box size="0.06 0.12 0.01"/></geometry>
    </collision>
  </link>
  <link name="kinect1">
    <inertial>
      <origin xyz="0.0000 0.0000 0.0000" rpy="0 0 0"/>
      <mass value="0.45"/>
      <inertia ixx="0.00300" ixy="0" ixz="0" iyy="0.00019" iyz="0" izz="0.00308"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.06 0.28 0.04"/></geometry>
      <material name="kinect_black"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.06 0.28 0.04"/></geometry>
    </collision>
  </link>
  <link name="kinect_ir_optical"/>
  <link name="kinect_rgb_optical"/>
  <link name="kinect_projector"/>
  <joint name="torso_column_joint" type="fixed">
    <parent link="torso_base"/>
    <child link="torso_column"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="arm_mount_joint" type="fixed">
    <parent link="torso_column"/>
    <child link="arm_mount"/>
    <origin xyz="0.10 -0.15 0.78" rpy="0 0 0"/>
  </joint>
  <joint name="head_pan" type="revolute">
    <parent link="torso_column"/>
    <child link="head_pan_link"/>
    <origin xyz="0 0.10 1.35" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.775" upper="2.775" velocity="1.0" effort="6"/>
  </joint>
  <joint name="head_tilt" type="revolute">
    <parent link="head_pan_link"/>
    <child link="head_tilt_link"/>
    <origin xyz="0 0 0.07" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.82" upper="0.52" velocity="1.0" effort="6"/>
  </joint>
  <joint name="kinect1_joint" type="fixed">
    <parent link="head_tilt_link"/>
    <child link="kinect1"/>
    <origin xyz="0.01 0 0.045" rpy="0 0 0"/>
  </joint>
  <joint name="kinect_ir_optical_joint" type="fixed">
    <parent link="kinect1"/>
    <child link="kinect_ir_optical"/>
    <origin xyz="0.03 0.04 0" rpy="-1.5707963267948966 0 -1.5707963267948966"/>
  </joint>
  <joint name="kinect_rgb_optical_joint" type="fixed">
    <parent link="kinect1"/>
    <child link="kinect_rgb_optical"/>
    <origin xyz="0.03 0.015 0" rpy="-1.5707963267948966 0 -1.5707963267948966"/>
  </joint>
  <joint name="kinect_projector_joint" type="fixed">
    <parent link="kinect1"/>
    <child link="kinect_projector"/>
    <origin xyz="0.03 -0.035 0" rpy="-1.5707963267948966 0 -1.5707963267948966"/>
  </joint>
</robot>
