<!-- The paper's two-link direct-drive arm (Section 6, eqs. (29)-(31)) in the horizontal x-y plane:
     joints about +z, gravity along -z, so gravity does no work (g(q) = 0 as in (29)).
     Link masses, lengths and inertias reproduce the paper's p1 = 3.4, p2 = 0.4, p3 = 0.3 kg m^2
     of (30) (derivation in docs/mujoco.md; checked by tests/test_assets.py against mj_fullM):
       l1 = 0.4 m; link 1: m1 = 10 kg, c1 = 0.3 m, I1 = 1.78 kg m^2 (includes the shoulder rotor
       and the elbow motor's stator); link 2: m2 = 2 kg, c2 = 0.375 m, I2 = 0.11875 kg m^2
       p1 = I1 + m1 c1^2 + I2 + m2 (l1^2 + c2^2) = 1.78 + 0.9 + 0.11875 + 2 (0.16 + 0.140625) = 3.4
       p2 = I2 + m2 c2^2 = 0.11875 + 0.28125 = 0.4
       p3 = m2 l1 c2 = 2 * 0.4 * 0.375 = 0.3
     Friction as in tvadapt's paper-two-link scenarios (viscous 0.3, 0.18 N m s; Coulomb 1.2,
     0.4 N m); torque limits of the NSK motors, 240 and 40 N m. -->
<mujoco model="two-link">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="0.0005" integrator="RK4" gravity="0 0 -9.81"/>
  <default>
    <geom contype="0" conaffinity="0" rgba="0.6 0.6 0.7 1"/>
    <joint type="hinge" axis="0 0 1"/>
  </default>
  <worldbody>
    <body name="link1" pos="0 0 0">
      <joint name="joint1" damping="0.3" frictionloss="1.2"/>
      <inertial pos="0.3 0 0" mass="10.0" diaginertia="0.05 1.78 1.78"/>
      <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.04"/>
      <body name="link2" pos="0.4 0 0">
        <joint name="joint2" damping="0.18" frictionloss="0.4"/>
        <inertial pos="0.375 0 0" mass="2.0" diaginertia="0.005 0.11875 0.11875"/>
        <geom type="capsule" fromto="0 0 0 0.75 0 0" size="0.02"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="motor1" joint="joint1" gear="1" ctrlrange="-240 240" forcerange="-240 240"/>
    <motor name="motor2" joint="joint2" gear="1" ctrlrange="-40 40" forcerange="-40 40"/>
  </actuator>
</mujoco>
