<!--
  Scene of seed 001, section 7.1 (Figs 1, 4): the arm between two conveyors with the 0.2 m obstacle.
  Positions are the source's (Table 6, section 7.1) turned by pi about z0 into the DH frame of Table 1
  (the source's Table 6 is the DH forward kinematics of Table 4 turned by pi; docs/errata/pickplace.md
  E001-01), so that the arm actually reaches the conveyors and passes over the obstacle.
  Scenery is visual only (contype = conaffinity = 0): the source models no contact.
-->
<mujoco model="pickplace_scene">
  <include file="pickplace_arm.xml"/>

  <visual>
    <headlight diffuse="0.5 0.5 0.5" ambient="0.3 0.3 0.3"/>
    <global offwidth="640" offheight="480"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.82 0.8" rgb2="0.72 0.72 0.7" width="512" height="512"/>
    <material name="floor_mat" texture="grid" texrepeat="6 6" reflectance="0.05"/>
  </asset>

  <default>
    <default class="scenery">
      <geom contype="0" conaffinity="0" group="0" density="0"/>
    </default>
  </default>

  <worldbody>
    <light name="sun" pos="0 0 6" dir="0 0 -1" directional="true"/>
    <geom name="floor" class="scenery" type="plane" size="5 5 0.05" material="floor_mat"/>
    <geom name="base_plate" class="scenery" type="cylinder" size="0.3 0.02" pos="0 0 0.02" rgba="0.2 0.2 0.2 1"/>
    <!-- conveyor 2 (pick, section 1 item 4): under the pick point (-1.5731, 0); belt top at 0.7 m = bottom of
         the carton held at the gripper (carton centred on the gripper, 1 m tall, gripper at 1.2071 m) -->
    <geom name="conveyor2" class="scenery" type="box" pos="-1.5731 0.95 0.35" size="0.6 1.55 0.35" rgba="0.2 0.35 0.6 1"/>
    <!-- conveyor 1 (drop): under the drop point (0, -1.5731) -->
    <geom name="conveyor1" class="scenery" type="box" pos="0.95 -1.5731 0.35" size="1.55 0.6 0.35" rgba="0.2 0.55 0.3 1"/>
    <!-- obstacle, 0.2 m cube on the floor "at (1.0607, 1.0607, 0)" (section 7.1), turned by pi into the DH frame -->
    <geom name="obstacle" class="scenery" type="box" pos="-1.0607 -1.0607 0.1" size="0.1 0.1 0.1" rgba="0.8 0.1 0.1 1"/>
    <camera name="overview" pos="3.2 2.2 3.0" xyaxes="-0.5967 0.8025 0 -0.3433 -0.2552 0.9039" fovy="55"/>
    <camera name="top" pos="-0.6 -0.6 7" xyaxes="1 0 0 0 1 0" fovy="50"/>
  </worldbody>
</mujoco>
