<!-- The filling arm of tvadapt (docs/mujoco.md): a three-link planar arm in the vertical x-z plane
     carrying a container at the wrist whose contents (body "payload") fill and pour.
     Joints: revolute about (0, -1, 0), so a positive angle raises the link (x towards +z); q = 0
     puts every link along +x. Gravity 9.81 m/s^2 along -z. The payload's mass is time-varying in
     tvadapt scenarios (mujoco_bodies = { payload = "m_p" }); 1.0 kg here is its nominal value and
     its inertia about its centre of mass is 0.001 kg m^2 per kg on every axis.
     Must describe the same robot as filling-arm.urdf (checked by tests/test_assets.py). -->
<mujoco model="filling-arm">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="0.0005" integrator="RK4" gravity="0 0 -9.81"/>
  <default>
    <geom contype="0" conaffinity="0" rgba="0.6 0.6 0.7 1"/>
    <joint type="hinge" axis="0 -1 0"/>
  </default>
  <worldbody>
    <body name="link1" pos="0 0 0">
      <joint name="joint1" damping="0.5" frictionloss="0.8"/>
      <inertial pos="0.25 0 0" mass="4.0" diaginertia="0.09 0.09 0.09"/>
      <geom type="capsule" fromto="0 0 0 0.5 0 0" size="0.03"/>
      <body name="link2" pos="0.5 0 0">
        <joint name="joint2" damping="0.3" frictionloss="0.5"/>
        <inertial pos="0.2 0 0" mass="2.5" diaginertia="0.035 0.035 0.035"/>
        <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.025"/>
        <body name="link3" pos="0.4 0 0">
          <joint name="joint3" damping="0.05" frictionloss="0.1"/>
          <inertial pos="0.08 0 0" mass="0.6" diaginertia="0.002 0.002 0.002"/>
          <geom type="capsule" fromto="0 0 0 0.15 0 0" size="0.02"/>
          <body name="payload" pos="0.15 0 0">
            <inertial pos="0 0 0" mass="1.0" diaginertia="0.001 0.001 0.001"/>
            <geom type="sphere" size="0.05" rgba="0.2 0.4 0.9 0.6"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="motor1" joint="joint1" gear="1" ctrlrange="-150 150" forcerange="-150 150"/>
    <motor name="motor2" joint="joint2" gear="1" ctrlrange="-80 80" forcerange="-80 80"/>
    <motor name="motor3" joint="joint3" gear="1" ctrlrange="-20 20" forcerange="-20 20"/>
  </actuator>
</mujoco>
