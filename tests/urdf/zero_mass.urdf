<?xml version="1.0"?>
<!-- A link of zero mass between two joints (a gimbal), and one with zero mass but rotational inertia
     (Pinocchio keeps it; so must appell). -->
<robot name="zero_mass">
  <link name="base"/>
  <link name="gimbal"><inertial><mass value="0"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="rotor"><inertial><origin xyz="0.02 0 0"/><mass value="0"/>
    <inertia ixx="0.003" iyy="0.002" izz="0.002" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="arm"><inertial><origin xyz="0.2 0 0"/><mass value="1.1"/>
    <inertia ixx="0.001" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="gimbal"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="gimbal"/><child link="rotor"/>
    <origin xyz="0 0 0"/><axis xyz="1 0 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j3" type="revolute"><parent link="rotor"/><child link="arm"/>
    <origin xyz="0.05 0 0" rpy="0 0.3 0"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
</robot>
