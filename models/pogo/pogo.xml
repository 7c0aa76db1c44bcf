<!--
  RoboPogo reaction-wheel inverted pendulum, seed 003 (internship report), sec. 2.2-2.4, fig. 6,
  appendix A2 parameter block.  2-D model: the rod pivots at its foot a (hinge "foot", about y);
  on top (at l) the inertia module carries the extra mass me and the perpendicular wheel pair; the
  rotating wheel pair (hoops, radius Rr, mass mm = 2·mw) turns on hinge "wheel_spin" relative to the
  rod, driven by a Maxon RE-max 29 (native dcmotor) through gear κ.
  SI units throughout; every number and its conversion is listed in README.md.  The values written
  here are the as-run nominal design (κ = 8, mw = 0.26 kg, appendix inertia c_rr = 3);
  mjarm.systems.pogo.build_spec() rewrites masses, inertias, gear and motor constants from a
  ParamSet through MjSpec edits.

  Angles: qpos[foot] = α1 (0 = upright, positive tips the top toward +x), qpos[wheel_spin] = α2
  (wheel relative to rod), exactly the report's fig. 6 coordinates.
  Geoms are visual only (massless, no collisions): every mass is an explicit <inertial>.
-->
<mujoco model="pogo">
  <compiler angle="radian" autolimits="true"/>
  <!-- Euler: MuJoCo integrates the dcmotor current exactly under Euler/implicitfast (only to first
       order under RK4); g = 9.807 m/s² as in appendix A2. -->
  <option timestep="0.0005" integrator="Euler" gravity="0 0 -9.807"/>

  <default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" mass="0"/>
    </default>
  </default>

  <asset>
    <material name="rod" rgba="0.12 0.47 0.71 1"/>
    <material name="module" rgba="0.35 0.35 0.38 1"/>
    <material name="wheel" rgba="0.85 0.65 0.13 1"/>
    <material name="perp_wheel" rgba="0.6 0.5 0.2 1"/>
    <material name="marker" rgba="0.84 0.15 0.16 1"/>
  </asset>

  <worldbody>
    <body name="rod" pos="0 0 0">
      <joint name="foot" type="hinge" axis="0 1 0" damping="0" armature="0"/>
      <!-- rod: mr = 1 kg at β·l = 0.175 m; own inertia about y: μ·mr·l² + ν·mr·r²
           = (1/12)(0.35²) + (1/12)(0.1²) = 0.011041667 kg·m² -->
      <inertial pos="0 0 0.175" mass="1" diaginertia="0.011041667 0.011041667 0.000833333"/>
      <geom name="rod_bar" class="visual" type="box" pos="0 0 0.175" size="0.05 0.01 0.175" material="rod"/>
      <geom name="foot_pin" class="visual" type="cylinder" pos="0 0 0" euler="1.5707963 0 0" size="0.012 0.03" material="module"/>
      <!-- accelerometer / gyro at acc·l = 0.1 × 0.35 m from the foot (appendix A2 "acc = 0.1") -->
      <site name="imu" pos="0 0 0.035" size="0.008"/>
      <body name="module" pos="0 0 0.35">
        <!-- me = 0.6 kg (motors, batteries, electronics, point mass) + perpendicular wheel pair
             mm = 2·0.26 = 0.52 kg at l: mass 1.12 kg; inertia about y: c_rr·mm·Rr² = 3 × 0.52 × 0.1²
             = 0.0156 kg·m² (appendix "3*mm*Rr^2"; first principles would be ½·mm·Rr², errata E003-01).
             x/z entries only keep the inertia physical (planar model: only y matters). -->
        <inertial pos="0 0 0" mass="1.12" diaginertia="0.0156 0.0156 0.0156"/>
        <geom name="module_box" class="visual" type="box" size="0.04 0.04 0.03" material="module"/>
        <geom name="perp_wheel_left" class="visual" type="cylinder" pos="0.06 0 0" euler="0 1.5707963 0" size="0.1 0.004" material="perp_wheel"/>
        <geom name="perp_wheel_right" class="visual" type="cylinder" pos="-0.06 0 0" euler="0 1.5707963 0" size="0.1 0.004" material="perp_wheel"/>
        <body name="wheel" pos="0 0 0">
          <joint name="wheel_spin" type="hinge" axis="0 1 0" damping="0" armature="0"/>
          <!-- rotating wheel pair: mm = 0.52 kg hoops of radius Rr = 0.1 m; spin inertia
               Imc = τ·mm·Rr² = 0.0052 kg·m² (τ = 1, hoop); about a diameter ½·mm·Rr² -->
          <inertial pos="0 0 0" mass="0.52" diaginertia="0.0026 0.0052 0.0026"/>
          <geom name="wheel_front" class="visual" type="cylinder" pos="0 0.05 0" euler="1.5707963 0 0" size="0.1 0.004" material="wheel"/>
          <geom name="wheel_back" class="visual" type="cylinder" pos="0 -0.05 0" euler="1.5707963 0 0" size="0.1 0.004" material="wheel"/>
          <geom name="wheel_marker" class="visual" type="box" pos="0.07 0.056 0" size="0.03 0.003 0.008" material="marker"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- Maxon RE-max 29 (appendix A2): Ke = 24 V / (8790 rpm · π/30) = 0.02607316 V·s/rad = Kt [N·m/A]
         (SI, so one motor constant); R = 2.45 Ω; L = (L/R)·R = 0.01 s × 2.45 Ω = 0.0245 H;
         gear κ = 8; supply ±24 V.  No rotor inertia or friction (the report has none: τ includes
         the rotor). ctrl = terminal voltage [V], act = armature current [A]. -->
    <dcmotor name="motor" joint="wheel_spin" gear="8" motorconst="0.02607316 0.02607316" resistance="2.45"
             inductance="0.0245 0" ctrlrange="-24 24"/>
  </actuator>

  <sensor>
    <jointpos name="alpha1" joint="foot"/>
    <jointpos name="alpha2" joint="wheel_spin"/>
    <jointvel name="alpha1_rate" joint="foot"/>
    <jointvel name="alpha2_rate" joint="wheel_spin"/>
    <gyro name="gyro" site="imu"/>
    <accelerometer name="accel" site="imu"/>
  </sensor>

  <keyframe>
    <key name="home" qpos="0 0" qvel="0 0" act="0" ctrl="0"/>
  </keyframe>
</mujoco>
