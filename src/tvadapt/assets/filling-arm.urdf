<?xml version="1.0"?>
<!-- The filling arm of tvadapt (docs/mujoco.md), the same robot as filling-arm.xml (MJCF).
     A three-link planar arm in the vertical x-z plane; joints revolute about (0, -1, 0), so a
     positive angle raises the link; q = 0 puts every link along +x; gravity along -z.
     The link "payload" (the container's contents) is fixed to link3, nominal mass 1.0 kg, inertia
     0.001 kg m^2 per kg about its centre of mass; tvadapt.models._urdf makes its mass time-varying.
     Joint friction (viscous, Coulomb) in <dynamics>, torque limits in <limit effort>. -->
<robot name="filling-arm">
  <link name="base"/>
  <link name="link1">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.09" ixy="0" ixz="0" iyy="0.09" iyz="0" izz="0.09"/>
    </inertial>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.035" ixy="0" ixz="0" iyy="0.035" iyz="0" izz="0.035"/>
    </inertial>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="0.08 0 0" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/>
    </inertial>
  </link>
  <link name="payload">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1000" upper="1000" effort="150" velocity="20"/>
    <dynamics damping="0.5" friction="0.8"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1000" upper="1000" effort="80" velocity="20"/>
    <dynamics damping="0.3" friction="0.5"/>
  </joint>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1000" upper="1000" effort="20" velocity="20"/>
    <dynamics damping="0.05" friction="0.1"/>
  </joint>
  <joint name="payload_mount" type="fixed">
    <parent link="link3"/>
    <child link="payload"/>
    <origin xyz="0.15 0 0" rpy="0 0 0"/>
  </joint>
</robot>
