<!-- Scene for renders: the pogo on a stand (the pivot 0.6 m above the floor so the 160° free
     swing hangs clear), lights and a named side camera looking along the hinge axis. -->
<mujoco model="pogo_scene">
  <include file="pogo.xml"/>
  <visual>
    <global offwidth="1280" offheight="960"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5"/>
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" width="256" height="256" rgb1="0.92 0.92 0.92" rgb2="0.82 0.82 0.84"/>
    <material name="floor" texture="grid" texrepeat="8 8"/>
    <material name="stand" rgba="0.5 0.5 0.5 1"/>
  </asset>
  <worldbody>
    <light name="key" pos="0.4 -1.0 1.2" dir="-0.3 0.8 -0.6" diffuse="0.6 0.6 0.6"/>
    <geom name="floor" type="plane" pos="0 0 -0.6" size="2 2 0.01" material="floor" contype="0" conaffinity="0"/>
    <geom name="stand_post" type="box" pos="0 0.09 -0.3" size="0.015 0.015 0.3" material="stand" contype="0" conaffinity="0"/>
    <camera name="side" pos="0 -1.9 0.05" xyaxes="1 0 0 0 0 1" fovy="45"/>
  </worldbody>
</mujoco>
