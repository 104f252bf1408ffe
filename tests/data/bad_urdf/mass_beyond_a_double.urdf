<?xml version="1.0"?>
<robot name="arm">
  <link name="base"/>
  <joint name="j1" type="prismatic">
    <parent link="base"/><child link="l1"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
  </joint>
  <link name="l1"><inertial><mass value="1"/>
    <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
  <joint name="j2" type="revolute">
    <parent link="l1"/><child link="l2"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
  </joint>
  <link name="l2"><inertial><origin xyz="0.5 0 0"/><mass value="1e999"/>
    <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
  <joint name="j3" type="revolute">
    <parent link="l2"/><child link="l3"/><origin xyz="1 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
  </joint>
  <link name="l3"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>
    <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
  <joint name="tool" type="fixed"><parent link="l3"/><child link="tool"/><origin xyz="1 0 0"/></joint>
  <link name="tool"/>
</robot>
