<?xml version="1.0"?>
<!-- The paper's two-link direct-drive arm (Section 6), the same robot as two-link.xml (MJCF):
     horizontal x-y plane, joints about +z, masses and inertias reproducing p1 = 3.4, p2 = 0.4,
     p3 = 0.3 of (30) (derivation in two-link.xml and docs/mujoco.md). -->
<robot name="two-link">
  <link name="base"/>
  <link name="link1">
    <inertial>
      <origin xyz="0.3 0 0" rpy="0 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="1.78" iyz="0" izz="1.78"/>
    </inertial>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0.375 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.11875" iyz="0" izz="0.11875"/>
    </inertial>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1000" upper="1000" effort="240" velocity="50"/>
    <dynamics damping="0.3" friction="1.2"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1000" upper="1000" effort="40" velocity="50"/>
    <dynamics damping="0.18" friction="0.4"/>
  </joint>
</robot>
