<?xml version="1.0"?>
<!-- A mount tilted at rpy (1.2, 0.3, 0) on the world, then an arm with odd axes: for base="mount",
     gravity is the world's -z seen from the mount. -->
<robot name="tilted">
  <link name="world"/>
  <link name="mount"><inertial><mass value="3"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="upper"><inertial><origin xyz="0.1 0.02 -0.03" rpy="0.2 -0.1 0.4"/><mass value="1.5"/>
    <inertia ixx="0.004" iyy="0.011" izz="0.012" ixy="0.0003" ixz="-0.0002" iyz="0.0001"/></inertial></link>
  <link name="lower"><inertial><origin xyz="0.15 0 0.01"/><mass value="0.8"/>
    <inertia ixx="0.001" iyy="0.006" izz="0.0062" ixy="0" ixz="0.0001" iyz="0"/></inertial></link>
  <link name="ram"><inertial><origin xyz="0.05 0.01 0"/><mass value="0.4"/>
    <inertia ixx="0.0002" iyy="0.0009" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="mount_fix" type="fixed"><parent link="world"/><child link="mount"/>
    <origin xyz="0.2 -0.1 0.5" rpy="1.2 0.3 0"/></joint>
  <joint name="shoulder" type="revolute"><parent link="mount"/><child link="upper"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0.2 0.6 -0.7"/>
    <limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
  <joint name="elbow" type="continuous"><parent link="upper"/><child link="lower"/>
    <origin xyz="0.3 0.05 0" rpy="0.5 0 -0.2"/><axis xyz="0 1 0"/></joint>
  <joint name="slide" type="prismatic"><parent link="lower"/><child link="ram"/>
    <origin xyz="0.25 0 0"/><axis xyz="1 0 1"/><limit lower="-0.1" upper="0.1" effort="10" velocity="1"/></joint>
</robot>
