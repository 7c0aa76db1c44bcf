<!-- Agilino differential-drive AGV (seed 004, ch. 7).  All numbers SI; their derivation is in README.md.
     The values here are the nominal ones (the published parameter set, friction on, no trolley):
     mjarm.systems.agv.build_spec() rewrites masses, inertias, motor constants and friction from its
     ParamSet through MjSpec, and with the defaults yields this file's model (test_agv_model.py). -->
<mujoco model="agv">
  <compiler angle="radian" autolimits="true"/>
  <!-- 0.1 ms step: MuJoCo integrates the dcmotor + inertia to first order in h; measured error of a
       voltage step vs the exact motor TF: 3 % of the final speed at 0.5 ms, 0.7 % at 0.1 ms (README).
       implicitfast integrates the reflected viscous friction implicitly and the dcmotor current exactly. -->
  <option timestep="0.0001" integrator="implicitfast" cone="elliptic" impratio="10"/>

  <default>
    <default class="agv">
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0" density="0"/>
      </default>
      <default class="wheel_collision">
        <!-- rolling contact: a sphere of the wheel radius touches the floor at one point under the axle -->
        <geom type="sphere" size="0.1" group="3" condim="3" friction="1.0 0.005 0.0001" density="0"
              solref="0.004 1"/>
      </default>
      <default class="skid">
        <!-- passive support: frictionless skid (condim 1 = normal force only; priority makes it win the
             contact-parameter mix with the floor), so it takes no traction.  Its contact is 25x softer than the wheels' (solref time constant
             0.02 s vs 0.004 s) so that the wheels carry almost all the weight the traction needs -->
        <geom type="sphere" size="0.03" group="3" condim="1" priority="1" density="0" solref="0.02 1"/>
      </default>
      <default class="wheel">
        <joint type="hinge" axis="0 1 0"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="chassis" pos="0 0 0.1" childclass="agv">
      <freejoint name="chassis"/>
      <!-- mass and yaw inertia of the chassis = thesis M, J minus the two wheel bodies (README) -->
      <inertial pos="0 0 0.1" mass="57.5" diaginertia="2.0 2.5 3.7548"/>
      <geom name="chassis_shell" class="visual" type="box" pos="0 0 0.12" size="0.35 0.2 0.1" rgba="0.85 0.55 0.15 1"/>
      <geom name="chassis_top" class="visual" type="box" pos="0 0 0.25" size="0.3 0.18 0.03" rgba="0.2 0.2 0.2 1"/>
      <site name="logic_centre" pos="0 0 -0.1" size="0.02" rgba="1 0 0 1"/>
      <!-- skids 0.3 m ahead of and behind the axle; sphere centre 0.03 m above the floor -->
      <geom name="skid_front" class="skid" pos="0.3 0 -0.07"/>
      <geom name="skid_rear" class="skid" pos="-0.3 0 -0.07"/>
      <body name="wheel_left" pos="0 0.25 0">
        <joint name="wheel_left" class="wheel" frictionloss="5.175"/>
        <!-- the wheel's own spin inertia is neglected by the thesis (eq 7.4); kept tiny and positive -->
        <inertial pos="0 0 0" mass="0.2" diaginertia="1e-4 1e-4 1e-4"/>
        <geom name="wheel_left_collision" class="wheel_collision"/>
        <geom name="wheel_left_visual" class="visual" type="cylinder" size="0.1 0.025" zaxis="0 1 0" rgba="0.1 0.1 0.1 1"/>
        <geom name="wheel_left_spoke" class="visual" type="box" size="0.08 0.027 0.01" rgba="0.8 0.8 0.8 1"/>
      </body>
      <body name="wheel_right" pos="0 -0.25 0">
        <joint name="wheel_right" class="wheel" frictionloss="5.175"/>
        <inertial pos="0 0 0" mass="0.2" diaginertia="1e-4 1e-4 1e-4"/>
        <geom name="wheel_right_collision" class="wheel_collision"/>
        <geom name="wheel_right_visual" class="visual" type="cylinder" size="0.1 0.025" zaxis="0 1 0" rgba="0.1 0.1 0.1 1"/>
        <geom name="wheel_right_spoke" class="visual" type="box" size="0.08 0.027 0.01" rgba="0.8 0.8 0.8 1"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- brushless motor as its DC equivalent (Fig 7.1): Km = Kw = 0.095 N m/A = V s/rad; Ra, La from
         eq 7.19; armature = J_M + J_GB (motor side, reflected by gear^2); damping = viscous part of eq 6.9
         at the motor shaft (reflected by gear^2).  The Coulomb part of eq 6.9 is the joint frictionloss
         n * 0.207 = 5.175 N m on the wheel joints (build_spec(friction=False) zeroes both). -->
    <dcmotor name="motor_left" joint="wheel_left" gear="25" motorconst="0.095 0.095" resistance="0.0446948124"
             inductance="1.22016838e-4 0" armature="3.277e-4" damping="0.0029"/>
    <dcmotor name="motor_right" joint="wheel_right" gear="25" motorconst="0.095 0.095" resistance="0.0446948124"
             inductance="1.22016838e-4 0" armature="3.277e-4" damping="0.0032"/>
  </actuator>

  <sensor>
    <jointvel name="wheel_left_speed" joint="wheel_left"/>
    <jointvel name="wheel_right_speed" joint="wheel_right"/>
    <framelinvel name="chassis_linvel" objtype="site" objname="logic_centre"/>
    <frameangvel name="chassis_angvel" objtype="site" objname="logic_centre"/>
  </sensor>
</mujoco>
