<!--
  Three-link revolute (point-mass) arm of Kalogiros (1987), NPS thesis, ch. VII (Fig. 7.1,
  eqs. 7.3-7.5, Appendix G), driven by the Table 1 servo motor on every joint (ch. VIII).
  SI units throughout; the thesis' in-oz-s values and every conversion are listed in README.md.
  The values written here are the nominal, unloaded set; mjarm.systems.revolute.build_spec()
  rewrites masses, link lengths, payload, motor constants and gravity from a ParamSet through
  MjSpec edits.

  Kinematics (Appendix G, eqs. G.5-G.7, G.14-G.16):
    waist    : vertical axis (+z) at the base; link 1 is vertical, length d1 = 15 in = 0.381 m,
               m1 lumped at its top (on the waist axis, so it adds no inertia: G.3).
    shoulder : horizontal axis at the top of link 1; axis (0,-1,0) so that +theta2 raises link 2
               (z2 = d1 + d2 sin theta2, G.7); link 2 length d2 = 10 in = 0.254 m, m2 at its end.
    elbow    : horizontal axis at the end of link 2, parallel to the shoulder; link 3 length
               d3 = 10 in = 0.254 m, m3 at its end.
    payload  : the gripper's LOAD, a point mass at the end of link 3 (coincident with m3, i.e. the
               thesis' m3 becomes m3 + LOAD; see README and docs/errata/revolute.md E000-V01).
  Links are massless (ch. VII.B).  A point mass is given the tiny isotropic inertia
  1e-10 kg m^2 (MuJoCo requires a positive inertia on a moving body); its exact contribution
  (M11 += 3I, M22 += 2I, M33 += I, M23 += I, no bias force) is accounted for in the tests.
  Direct drive (gear 1): the rotor inertia Jm and damping Bm are the actuator's armature and
  damping.  Geoms are visual only (massless, no collisions).
-->
<mujoco model="revolute_arm">
  <compiler angle="radian" autolimits="true"/>
  <!-- g = 386.4 in/s^2 (ch. VII) = 9.814560 m/s^2; gravity is switched on by build_spec(gravity=True) -->
  <option timestep="5e-05" integrator="Euler" gravity="0 0 0"/>

  <default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" mass="0"/>
    </default>
    <default class="revolute">
      <joint type="hinge" damping="0" armature="0" limited="false"/>
    </default>
  </default>

  <asset>
    <material name="frame" rgba="0.55 0.57 0.6 1"/>
    <material name="link1" rgba="0.12 0.47 0.71 1"/>
    <material name="link2" rgba="0.84 0.15 0.16 1"/>
    <material name="link3" rgba="0.17 0.63 0.17 1"/>
    <material name="motor" rgba="0.15 0.15 0.15 1"/>
    <material name="mass" rgba="0.85 0.65 0.13 1"/>
    <material name="payload" rgba="0.58 0.40 0.74 1"/>
  </asset>

  <worldbody>
    <geom name="base" class="visual" type="cylinder" pos="0 0 -0.01" size="0.06 0.01" material="frame"/>
    <body name="link1" pos="0 0 0">
      <joint name="waist" class="revolute" axis="0 0 1"/>
      <!-- m1 = 0.268 oz s^2/in = 2.933374 kg at the top of link 1 (on the waist axis) -->
      <inertial pos="0 0 0.381" mass="2.933374" diaginertia="1e-10 1e-10 1e-10"/>
      <geom name="waist_motor" class="visual" type="cylinder" pos="0 0 0.02" size="0.025 0.02" material="motor"/>
      <geom name="link1_rod" class="visual" type="capsule" fromto="0 0 0 0 0 0.381" size="0.008" material="link1"/>
      <geom name="m1_ball" class="visual" type="sphere" pos="0 0 0.381" size="0.018" material="mass"/>
      <body name="link2" pos="0 0 0.381">
        <joint name="shoulder" class="revolute" axis="0 -1 0"/>
        <!-- m2 = 0.227 oz s^2/in = 2.484612 kg at the end of link 2 (d2 = 10 in = 0.254 m) -->
        <inertial pos="0.254 0 0" mass="2.484612" diaginertia="1e-10 1e-10 1e-10"/>
        <geom name="shoulder_motor" class="visual" type="cylinder" pos="0 -0.03 0" euler="1.5707963 0 0" size="0.02 0.015" material="motor"/>
        <geom name="link2_rod" class="visual" type="capsule" fromto="0 0 0 0.254 0 0" size="0.007" material="link2"/>
        <geom name="m2_ball" class="visual" type="sphere" pos="0.254 0 0" size="0.016" material="mass"/>
        <body name="link3" pos="0.254 0 0">
          <joint name="elbow" class="revolute" axis="0 -1 0"/>
          <!-- m3 = 0.041 oz s^2/in = 0.448762 kg at the end of link 3 (d3 = 10 in = 0.254 m) -->
          <inertial pos="0.254 0 0" mass="0.4487625153" diaginertia="1e-10 1e-10 1e-10"/>
          <geom name="elbow_motor" class="visual" type="cylinder" pos="0 0.03 0" euler="1.5707963 0 0" size="0.015 0.012" material="motor"/>
          <geom name="link3_rod" class="visual" type="capsule" fromto="0 0 0 0.254 0 0" size="0.006" material="link3"/>
          <geom name="m3_ball" class="visual" type="sphere" pos="0.254 0 0" size="0.012" material="mass"/>
          <geom name="gripper_upper" class="visual" type="box" pos="0.27 0 0.012" size="0.016 0.004 0.003" material="link3"/>
          <geom name="gripper_lower" class="visual" type="box" pos="0.27 0 -0.012" size="0.016 0.004 0.003" material="link3"/>
          <site name="gripper" pos="0.254 0 0" size="0.004"/>
          <body name="payload" pos="0.254 0 0">
            <!-- the gripper's LOAD (point mass at the end of link 3); set by build_spec (0 = none) -->
            <inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>
            <geom name="payload_box" class="visual" type="box" pos="0.03 0 0" size="0.009 0.009 0.009" material="payload"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- Table 1 motor (ch. IV.B, ch. VIII.B), direct drive (gear 1):
         Kt = 14.4 oz in/A = 0.10168634 N m/A, Kv = 0.1012 V s/rad, R = 0.91 ohm, L = 100 uH,
         Jm = 0.033 oz in s^2 = 2.3303121e-4 kg m^2, Bm = 0.04297 oz in s/rad = 3.0343488e-4 N m s/rad
         ctrlrange = ±Vsat·sqrt(Kt/Kv) = ±150.36: the amplifier's ±150 V in the dcmotor's
         voltage units (mjarm.actuators.dcmotor_voltage_scale). -->
    <dcmotor name="waist_motor" joint="waist" gear="1" motorconst="0.10168634 0.1012" resistance="0.91"
             inductance="1e-4 0" armature="2.3303121e-4" damping="3.0343488e-4"
             ctrlrange="-150.360002 150.360002"/>
    <dcmotor name="shoulder_motor" joint="shoulder" gear="1" motorconst="0.10168634 0.1012" resistance="0.91"
             inductance="1e-4 0" armature="2.3303121e-4" damping="3.0343488e-4"
             ctrlrange="-150.360002 150.360002"/>
    <dcmotor name="elbow_motor" joint="elbow" gear="1" motorconst="0.10168634 0.1012" resistance="0.91"
             inductance="1e-4 0" armature="2.3303121e-4" damping="3.0343488e-4"
             ctrlrange="-150.360002 150.360002"/>
  </actuator>

  <sensor>
    <jointpos name="waist_pos" joint="waist"/>
    <jointpos name="shoulder_pos" joint="shoulder"/>
    <jointpos name="elbow_pos" joint="elbow"/>
    <jointvel name="waist_vel" joint="waist"/>
    <jointvel name="shoulder_vel" joint="shoulder"/>
    <jointvel name="elbow_vel" joint="elbow"/>
  </sensor>

  <keyframe>
    <key name="home" qpos="0 0 0" act="0 0 0"/>
  </keyframe>
</mujoco>
