<!--
  3-DOF pick-and-place arm of seed 001 ("Modelling, Analysis and Control of a Robotic Manipulator"),
  built from its DH table (Table 1):  T = Rz(theta) Tz(d1) Rx(pi/2) . Rz(alpha) Tx(a2) . Rz(beta) Tx(a3).
  Every number is explained in README.md; the Python ParamSet in src/mjarm/systems/pickplace.py is the
  single source of truth and tests/test_pickplace_model.py reads each value back from the compiled model.
  Units: SI (m, kg, kg m^2, rad).  Angles in this file are radians (compiler angle="radian").
  Link bodies: body frame = DH frame of the link (x along the link, z = joint axis), so the principal
  inertias below are the source's (Ixx, Iyy, Izz) of link i (section 6.2, eq. 43).
-->
<mujoco model="pickplace_arm">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81"/>

  <default>
    <default class="arm">
      <joint type="hinge" axis="0 0 1" limited="false" damping="0" armature="0"/>
      <motor ctrllimited="false" gear="1"/>
      <!-- visual only: the source has no contact; collision is off for every geom -->
      <geom contype="0" conaffinity="0" group="1" density="0"/>
    </default>
  </default>

  <worldbody>
    <!-- link 1: vertical column of height d1 = 1 m on the z0 axis, joint theta about z0 -->
    <body name="link1" pos="0 0 0">
      <joint name="theta" class="arm"/>
      <!-- uniform solid cylinder, r = 0.1 m, L = 1 m, m = 110 kg: Izz = m r^2/2, Ixx = Iyy = m(3r^2 + L^2)/12 -->
      <inertial pos="0 0 0.5" mass="110" diaginertia="9.441666666666666 9.441666666666666 0.55"/>
      <geom name="link1_geom" class="arm" type="cylinder" fromto="0 0 0 0 0 1" size="0.1" rgba="0.55 0.55 0.6 1"/>
      <!-- DH frame 1 at height d1, turned by alpha_1 = +pi/2 about x: x1 = x, y1 = z0, z1 = -y -->
      <body name="link2" pos="0 0 1" quat="0.7071067811865476 0.7071067811865476 0 0">
        <joint name="alpha" class="arm"/>
        <!-- r = 0.1 m, L = a2 = 1 m, m = 100 kg, COM at b = 0.5 m: Ixx = m r^2/2 (axial), Iyy = Izz = m(3r^2 + L^2)/12 -->
        <inertial pos="0.5 0 0" mass="100" diaginertia="0.5 8.583333333333334 8.583333333333334"/>
        <geom name="shoulder_geom" class="arm" type="cylinder" fromto="0 0 -0.13 0 0 0.13" size="0.13" rgba="0.3 0.3 0.35 1"/>
        <geom name="link2_geom" class="arm" type="capsule" fromto="0 0 0 1 0 0" size="0.1" rgba="0.95 0.55 0.1 1"/>
        <body name="link3" pos="1 0 0">
          <joint name="beta" class="arm"/>
          <!-- r = 0.1 m, L = a3 = 1 m, m = 125 kg, COM at 0.5 m -->
          <inertial pos="0.5 0 0" mass="125" diaginertia="0.625 10.729166666666666 10.729166666666666"/>
          <geom name="elbow_geom" class="arm" type="cylinder" fromto="0 0 -0.12 0 0 0.12" size="0.12" rgba="0.3 0.3 0.35 1"/>
          <geom name="link3_geom" class="arm" type="capsule" fromto="0 0 0 1 0 0" size="0.09" rgba="0.95 0.55 0.1 1"/>
          <site name="gripper" pos="1 0 0" size="0.04" rgba="1 0 0 1"/>
          <!-- the 30 kg carton (section 7), lumped at the gripper point (origin of F3) like the source's
               "payload part of link 3" (section 8.3); turned by -7pi/6 about z3 so that it stands upright
               at the pick and drop poses (alpha + beta = 7pi/6).  Box 1 x 1 x 0.5 m (0.5 m along the joint
               axis): I = m/12 (y^2+z^2, x^2+z^2, x^2+y^2) = (3.125, 3.125, 5); Ixx = Iyy, so the turn
               about z3 leaves the tensor diagonal in link 3's frame. -->
          <body name="carton" pos="1 0 0" quat="0.25881904510252074 0 0 0.9659258262890683">
            <inertial pos="0 0 0" mass="30" diaginertia="3.125 3.125 5"/>
            <geom name="carton_geom" class="arm" type="box" size="0.5 0.5 0.25" rgba="0.75 0.6 0.4 1"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- ideal torque sources (the source commands torques, section 8); driven by mjarm.actuators.TorqueDrive -->
    <motor name="tau_theta" class="arm" joint="theta"/>
    <motor name="tau_alpha" class="arm" joint="alpha"/>
    <motor name="tau_beta" class="arm" joint="beta"/>
  </actuator>

  <sensor>
    <jointpos name="theta_pos" joint="theta"/>
    <jointpos name="alpha_pos" joint="alpha"/>
    <jointpos name="beta_pos" joint="beta"/>
    <framepos name="gripper_pos" objtype="site" objname="gripper"/>
  </sensor>

  <keyframe>
    <!-- the pick pose, Table 2: (theta, alpha, beta) = (0, 3pi/4, 5pi/12) -->
    <key name="home" qpos="0 2.356194490192345 1.3089969389957472"/>
  </keyframe>
</mujoco>
