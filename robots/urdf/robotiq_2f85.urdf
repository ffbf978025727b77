<?xml version="1.0"?>
<!-- Robotiq 2F-85 modelled for segicp-dsr as two prismatic fingers (the real four-bar linkage keeps the pads
     parallel). Written from the public specification (85 mm stroke, pads about 22 x 8 x 19 mm), not copied.
     gripper_base's origin is the mounting face (z out of the flange, fingers close along y). finger_joint is
     each pad's distance from the centre plane: 0 = closed (pads touching), 0.0425 = fully open (85 mm gap);
     right_finger_joint mimics it in a frame turned 180 degrees about z. tcp lies between the pad centres. -->
<robot name="robotiq_2f85">
  <material name="robotiq_black"><color rgba="0.1 0.1 0.1 1.0"/></material>
  <material name="robotiq_grey"><color rgba="0.6 0.6 0.62 1.0"/></material>
  <material name="pad_rubber"><color rgba="0.15 0.15 0.15 1.0"/></material>
  <link name="gripper_base">
    <inertial>
      <origin xyz="0.0000 0.0000 0.0400" rpy="0 0 0"/>
      <mass value="0.75"/>
      <inertia ixx="0.00070" ixy="0" ixz="0" iyy="0.00070" iyz="0" izz="0.00060"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0375" length="0.06"/></geometry>
      <material name="robotiq_black"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0375" length="0.06"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0.07" rpy="0 0 0"/>
      <geometry><box size="0.06 0.11 0.02"/></geometry>
      <material name="robotiq_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.07" rpy="0 0 0"/>
      <geometry><box size="0.06 0.11 0.02"/></geometry>
    </collision>
  </link>
  <link name="left_finger">
    <inertial>
      <origin xyz="0.0000 0.0130 0.0275" rpy="0 0 0"/>
      <mass value="0.06"/>
      <inertia ixx="0.00002" ixy="0" ixz="0" iyy="0.00002" iyz="0" izz="0.00000"/>
    </inertial>
    <visual>
      <origin xyz="0 0.013 0.0275" rpy="0 0 0"/>
      <geometry><box size="0.022 0.01 0.055"/></geometry>
      <material name="robotiq_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0.013 0.0275" rpy="0 0 0"/>
      <geometry><box size="0.022 0.01 0.055"/></geometry>
    </collision>
  </link>
  <link name="left_pad">
    <inertial>
      <origin xyz="0.0000 0.0000 0.0000" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="0.00000" ixy="0" ixz="0" iyy="0.00000" iyz="0" izz="0.00000"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.022 0.008 0.019"/></geometry>
      <material name="pad_rubber"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.022 0.008 0.019"/></geometry>
    </collision>
  </link>
  <link name="right_finger">
    <inertial>
      <origin xyz="0.0000 0.0130 0.0275" rpy="0 0 0"/>
      <mass value="0.06"/>
      <inertia ixx="0.00002" ixy="0" ixz="0" iyy="0.00002" iyz="0" izz="0.00000"/>
    </inertial>
    <visual>
      <origin xyz="0 0.013 0.0275" rpy="0 0 0"/>
      <geometry><box size="0.022 0.01 0.055"/></geometry>
      <material name="robotiq_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0.013 0.0275" rpy="0 0 0"/>
      <geometry><box size="0.022 0.01 0.055"/></geometry>
    </collision>
  </link>
  <link name="right_pad">
    <inertial>
      <origin xyz="0.0000 0.0000 0.0000" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="0.00000" ixy="0" ixz="0" iyy="0.00000" iyz="0" izz="0.00000"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.022 0.008 0.019"/></geometry>
      <material name="pad_rubber"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.022 0.008 0.019"/></geometry>
    </collision>
  </link>
  <link name="tcp"/>
  <joint name="finger_joint" type="prismatic">
    <parent link="gripper_base"/>
    <child link="left_finger"/>
    <origin xyz="0 0 0.08" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.0425" velocity="0.075" effort="235"/>
  </joint>
  <joint name="right_finger_joint" type="prismatic">
    <parent link="gripper_base"/>
    <child link="right_finger"/>
    <origin xyz="0 0 0.08" rpy="0 0 3.141592653589793"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.0425" velocity="0.075" effort="235"/>
    <mimic joint="finger_joint" multiplier="1" offset="0"/>
  </joint>
  <joint name="left_pad_joint" type="fixed">
    <parent link="left_finger"/>
    <child link="left_pad"/>
    <origin xyz="0 0.004 0.045" rpy="0 0 0"/>
  </joint>
  <joint name="right_pad_joint" type="fixed">
    <parent link="right_finger"/>
    <child link="right_pad"/>
    <origin xyz="0 0.004 0.045" rpy="0 0 0"/>
  </joint>
  <joint name="tcp_joint" type="fixed">
    <parent link="gripper_base"/>
    <child link="tcp"/>
    <origin xyz="0 0 0.125" rpy="0 0 0"/>
  </joint>
</robot>
