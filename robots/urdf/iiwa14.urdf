<?xml version="1.0"?>
<!-- KUKA LBR iiwa14, written for segicp-dsr from public kinematic/dynamic figures (not a copy of any published
     model). All link frames are parallel at q = 0; joint k sits at the origin of iiwa_link_k. Joint axes
     alternate z, y, z, -y, z, y, z; 0.36/0.42/0.40/0.126 m offsets put the flange 1.306 m above the base.
     Geometry: <capsule radius length> is urdf-rs's extension (a cylinder of `length` along z, centred, with
     hemispherical caps). Inertias are those of solid cylinders of the link mass over each segment. -->
<robot name="iiwa14">
  <material name="kuka_orange"><color rgba="1.0 0.4 0.05 1.0"/></material>
  <material name="kuka_grey"><color rgba="0.55 0.55 0.57 1.0"/></material>
  <material name="flange_dark"><color rgba="0.2 0.2 0.22 1.0"/></material>
  <link name="iiwa_link_0">
    <inertial>
      <origin xyz="0.0000 0.0000 0.0788" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.02546" ixy="0" ixz="0" iyy="0.02546" iyz="0" izz="0.03025"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.07875" rpy="0 0 0"/>
      <geometry><cylinder radius="0.11" length="0.1575"/></geometry>
      <material name="kuka_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.07875" rpy="0 0 0"/>
      <geometry><cylinder radius="0.11" length="0.1575"/></geometry>
    </collision>
  </link>
  <link name="iiwa_link_1">
    <inertial>
      <origin xyz="0.0000 0.0000 0.1013" rpy="0 0 0"/>
      <mass value="5.76"/>
      <inertia ixx="0.02778" ixy="0" ixz="0" iyy="0.02778" iyz="0" izz="0.01620"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.06375" rpy="0 0 0"/>
      <geometry><capsule radius="0.075" length="0.1275"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.06375" rpy="0 0 0"/>
      <geometry><capsule radius="0.075" length="0.1275"/></geometry>
    </collision>
  </link>
  <link name="iiwa_link_2">
    <inertial>
      <origin xyz="0.0000 0.0000 0.1022" rpy="0 0 0"/>
      <mass value="6.35"/>
      <inertia ixx="0.03106" ixy="0" ixz="0" iyy="0.03106" iyz="0" izz="0.01786"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.06475" rpy="0 0 0"/>
      <geometry><capsule radius="0.075" length="0.1295"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.06475" rpy="0 0 0"/>
      <geometry><capsule radius="0.075" length="0.1295"/></geometry>
    </collision>
  </link>
  <link name="iiwa_link_3">
    <inertial>
      <origin xyz="0.0000 0.0000 0.1077" rpy="0 0 0"/>
      <mass value="3.5"/>
      <inertia ixx="0.01783" ixy="0" ixz="0" iyy="0.01783" iyz="0" izz="0.00858"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.07275" rpy="0 0 0"/>
      <geometry><capsule radius="0.07" length="0.1455"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.07275" rpy="0 0 0"/>
      <geometry><capsule radius="0.07" length="0.1455"/></geometry>
    </collision>
  </link>
  <link name="iiwa_link_4">
    <inertial>
      <origin xyz="0.0000 0.0000 0.0922" rpy="0 0 0"/>
      <mass value="3.5"/>
      <inertia ixx="0.01422" ixy="0" ixz="0" iyy="0.01422" iyz="0" izz="0.00858"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.05725" rpy="0 0 0"/>
      <geometry><capsule radius="0.07" length="0.1145"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.05725" rpy="0 0 0"/>
      <geometry><capsule radius="0.07" length="0.1145"/></geometry>
    </collision>
  </link>
  <link name="iiwa_link_5">
    <inertial>
      <origin xyz="0.0000 0.0000 0.1077" rpy="0 0 0"/>
      <mass value="3.5"/>
      <inertia ixx="0.01724" ixy="0" ixz="0" iyy="0.01724" iyz="0" izz="0.00739"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.07525" rpy="0 0 0"/>
      <geometry><capsule radius="0.065" length="0.1505"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.07525" rpy="0 0 0"/>
      <geometry><capsule radius="0.065" length="0.1505"/></geometry>
    </collision>
  </link>
  <link name="iiwa_link_6">
    <inertial>
      <origin xyz="0.0000 0.0000 0.0405" rpy="0 0 0"/>
      <mass value="1.8"/>
      <inertia ixx="0.00260" ixy="0" ixz="0" iyy="0.00260" iyz="0" izz="0.00324"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.01050" rpy="0 0 0"/>
      <geometry><capsule radius="0.06" length="0.0210"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.01050" rpy="0 0 0"/>
      <geometry><capsule radius="0.06" length="0.0210"/></geometry>
    </collision>
  </link>
  <link name="iiwa_link_7">
    <inertial>
      <origin xyz="0.0000 0.0000 0.0225" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.00081" ixy="0" ixz="0" iyy="0.00081" iyz="0" izz="0.00121"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.00000" rpy="0 0 0"/>
      <geometry><capsule radius="0.045" length="0.0000"/></geometry>
      <material name="kuka_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.00000" rpy="0 0 0"/>
      <geometry><capsule radius="0.045" length="0.0000"/></geometry>
    </collision>
  </link>
  <link name="iiwa_flange">
    <visual>
      <origin xyz="0 0 -0.005" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0315" length="0.01"/></geometry>
      <material name="flange_dark"/>
    </visual>
  </link>
  <joint name="iiwa_joint_1" type="revolute">
    <parent link="iiwa_link_0"/>
    <child link="iiwa_link_1"/>
    <origin xyz="0 0 0.1575" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967" upper="2.967" velocity="1.484" effort="320"/>
  </joint>
  <joint name="iiwa_joint_2" type="revolute">
    <parent link="iiwa_link_1"/>
    <child link="iiwa_link_2"/>
    <origin xyz="0 0 0.2025" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.094" upper="2.094" velocity="1.484" effort="320"/>
  </joint>
  <joint name="iiwa_joint_3" type="revolute">
    <parent link="iiwa_link_2"/>
    <child link="iiwa_link_3"/>
    <origin xyz="0 0 0.2045" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967" upper="2.967" velocity="1.745" effort="176"/>
  </joint>
  <joint name="iiwa_joint_4" type="revolute">
    <parent link="iiwa_link_3"/>
    <child link="iiwa_link_4"/>
    <origin xyz="0 0 0.2155" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.094" upper="2.094" velocity="1.309" effort="176"/>
  </joint>
  <joint name="iiwa_joint_5" type="revolute">
    <parent link="iiwa_link_4"/>
    <child link="iiwa_link_5"/>
    <origin xyz="0 0 0.1845" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967" upper="2.967" velocity="2.269" effort="110"/>
  </joint>
  <joint name="iiwa_joint_6" type="revolute">
    <parent link="iiwa_link_5"/>
    <child link="iiwa_link_6"/>
    <origin xyz="0 0 0.2155" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.094" upper="2.094" velocity="2.356" effort="40"/>
  </joint>
  <joint name="iiwa_joint_7" type="revolute">
    <parent link="iiwa_link_6"/>
    <child link="iiwa_link_7"/>
    <origin xyz="0 0 0.081" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.054" upper="3.054" velocity="2.356" effort="40"/>
  </joint>
  <joint name="iiwa_flange_joint" type="fixed">
    <parent link="iiwa_link_7"/>
    <child link="iiwa_flange"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
  </joint>
</robot>
