<!--
  Three-axis rectangular (Cartesian) rack-and-pinion arm of Kalogiros (1987), NPS thesis, ch. V
  (Fig. 2.2, eqs. 5.4-5.6, Appendix B).  SI units throughout; the thesis' in-oz-s values and the
  conversions are listed in README.md.  The values written here are the as-run, unloaded, nominal
  set; mjarm.systems.rectangular.build_spec() rewrites masses, payload, rotor inertia, gear and
  motor constants from a ParamSet through MjSpec edits.

  Kinematic chain (what each motor carries, eqs. 5.4-5.6):
    x carriage : m1 + mm (the z motor rides on it)      -> M1 = m1 + m2 + m3 + 2 mm + Load
    z link     : m3 + mm (the y motor rides on it)      -> M3 = m2 + m3 + mm + Load
    y link     : m2, with the gripper                   -> M2 = m2 + Load
    payload    : Load, welded to the gripper
  Each axis is a slide joint driven by a native <dcmotor> through the rack and pinion:
  gear = 1/r [rad/m] (force = torque / r, motor angle = slide / r); the rotor inertia Jm and
  damping Bm are the actuator's armature and damping, reflected through gear^2 by MuJoCo.
  Geoms are visual only (massless, no collisions): every mass is an explicit <inertial>.
-->
<mujoco model="rectangular_arm">
  <compiler angle="radian" autolimits="true"/>
  <!-- no geom collides (all are visual), so collision detection is switched off -->
  <option timestep="5e-05" integrator="Euler" gravity="0 0 0">
    <flag contact="disable"/>
  </option>

  <default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" mass="0"/>
    </default>
    <default class="axis">
      <joint type="slide" damping="0" armature="0" limited="false"/>
    </default>
  </default>

  <asset>
    <material name="frame" rgba="0.55 0.57 0.6 1"/>
    <material name="rack" rgba="0.35 0.35 0.38 1"/>
    <material name="x_link" rgba="0.12 0.47 0.71 1"/>
    <material name="z_link" rgba="0.17 0.63 0.17 1"/>
    <material name="y_link" rgba="0.84 0.15 0.16 1"/>
    <material name="motor" rgba="0.15 0.15 0.15 1"/>
    <material name="pinion" rgba="0.85 0.65 0.13 1"/>
    <material name="payload" rgba="0.58 0.40 0.74 1"/>
  </asset>

  <worldbody>
    <!-- fixed frame and the x rack -->
    <geom name="base" class="visual" type="box" pos="0.1 0 -0.02" size="0.16 0.05 0.01" material="frame"/>
    <geom name="x_rack" class="visual" type="box" pos="0.1 -0.03 0.0" size="0.15 0.004 0.004" material="rack"/>
    <body name="x_carriage" pos="0 0 0.02">
      <joint name="x" class="axis" axis="1 0 0"/>
      <!-- m1 (x carriage) + mm (z motor): 0.082 + 0.186 oz·s²/in = 2.933 kg (as-run, unloaded) -->
      <inertial pos="0 0 0" mass="2.933374" diaginertia="1e-4 1e-4 1e-4"/>
      <geom name="x_carriage_plate" class="visual" type="box" size="0.03 0.04 0.008" material="x_link"/>
      <geom name="z_motor" class="visual" type="cylinder" pos="0.02 0.025 0.02" size="0.01 0.012" material="motor"/>
      <geom name="x_motor" class="visual" type="cylinder" pos="0 -0.03 0.02" size="0.01 0.012" material="motor"/>
      <geom name="x_pinion" class="visual" type="cylinder" pos="0 -0.03 0.0" euler="1.5707963 0 0" size="0.0127 0.003" material="pinion"/>
      <geom name="z_rack" class="visual" type="box" pos="0.03 0.0 0.10" size="0.004 0.004 0.09" material="rack"/>
      <body name="z_link" pos="0 0 0.08">
        <joint name="z" class="axis" axis="0 0 1"/>
        <!-- m3 (z link) + mm (y motor): 0.041 + 0.186 oz·s²/in = 2.485 kg -->
        <inertial pos="0 0 0" mass="2.484612" diaginertia="1e-4 1e-4 1e-4"/>
        <geom name="z_link_block" class="visual" type="box" size="0.02 0.025 0.02" material="z_link"/>
        <geom name="y_motor" class="visual" type="cylinder" pos="-0.02 0.0 0.03" size="0.01 0.012" material="motor"/>
        <geom name="z_pinion" class="visual" type="cylinder" pos="0.03 0 0" euler="0 1.5707963 0" size="0.0127 0.003" material="pinion"/>
        <geom name="y_rack" class="visual" type="box" pos="0 0.05 0.03" size="0.004 0.09 0.004" material="rack"/>
        <body name="y_link" pos="0 0.02 0.045">
          <joint name="y" class="axis" axis="0 1 0"/>
          <!-- m2 (y link with gripper): 0.041 oz·s²/in = 0.4488 kg -->
          <inertial pos="0 0 0" mass="0.4487625153" diaginertia="1e-5 1e-5 1e-5"/>
          <geom name="y_arm" class="visual" type="box" pos="0 0.06 0" size="0.008 0.08 0.008" material="y_link"/>
          <geom name="y_pinion" class="visual" type="cylinder" pos="0 0 -0.015" euler="0 0 0" size="0.0127 0.003" material="pinion"/>
          <geom name="gripper_left" class="visual" type="box" pos="0.012 0.15 -0.01" size="0.003 0.01 0.02" material="y_link"/>
          <geom name="gripper_right" class="visual" type="box" pos="-0.012 0.15 -0.01" size="0.003 0.01 0.02" material="y_link"/>
          <site name="gripper" pos="0 0.15 -0.02" size="0.004"/>
          <body name="payload" pos="0 0.15 -0.035">
            <!-- the gripper's load; its mass is set by build_spec (0 = no payload) -->
            <inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>
            <geom name="payload_box" class="visual" type="box" size="0.009 0.009 0.009" material="payload"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- Table 1 motor: Kt = 14.4 oz·in/A = 0.101686 N·m/A, Kv = 0.1012 V·s/rad, R = 0.91 ohm,
         L = 100 uH, Jm = 0.033 oz·in·s² = 2.3303e-4 kg·m², Bm = 0.04297 oz·in·s/rad = 3.0343e-4 N·m·s.
         gear = 1/r = 1/(0.5 in) = 78.740 rad/m.  armature here is the as-run unloaded value
         (Jm + the listing's extra TM·(RO − RO²), see README).
         ctrlrange = ±Vsat·sqrt(Kt/Kv) = ±150.36: the amplifier's ±150 V in the dcmotor's
         voltage units (mjarm.actuators.dcmotor_voltage_scale). -->
    <dcmotor name="x_motor" joint="x" gear="78.74015748" motorconst="0.10168634 0.1012" resistance="0.91"
             inductance="1e-4 0" armature="0.0011792" damping="3.0343e-4"
             ctrlrange="-150.360002 150.360002"/>
    <dcmotor name="y_motor" joint="y" gear="78.74015748" motorconst="0.10168634 0.1012" resistance="0.91"
             inductance="1e-4 0" armature="0.0003054" damping="3.0343e-4"
             ctrlrange="-150.360002 150.360002"/>
    <dcmotor name="z_motor" joint="z" gear="78.74015748" motorconst="0.10168634 0.1012" resistance="0.91"
             inductance="1e-4 0" armature="0.0007061" damping="3.0343e-4"
             ctrlrange="-150.360002 150.360002"/>
  </actuator>

  <sensor>
    <jointpos name="x_pos" joint="x"/>
    <jointpos name="y_pos" joint="y"/>
    <jointpos name="z_pos" joint="z"/>
    <jointvel name="x_vel" joint="x"/>
    <jointvel name="y_vel" joint="y"/>
    <jointvel name="z_vel" joint="z"/>
  </sensor>

  <keyframe>
    <key name="home" qpos="0 0 0" act="0 0 0"/>
  </keyframe>
</mujoco>
