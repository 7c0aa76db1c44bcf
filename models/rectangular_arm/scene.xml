<!-- Scene for renders: the arm, a floor, lights and named cameras. -->
<mujoco model="rectangular_arm_scene">
  <include file="rectangular_arm.xml"/>
  <visual>
    <global offwidth="1280" offheight="960"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5"/>
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" width="256" height="256" rgb1="0.92 0.92 0.92" rgb2="0.82 0.82 0.84"/>
    <material name="floor" texture="grid" texrepeat="8 8"/>
  </asset>
  <worldbody>
    <light name="key" pos="0.3 -0.4 0.6" dir="-0.4 0.6 -0.7" diffuse="0.6 0.6 0.6"/>
    <geom name="floor" type="plane" pos="0 0 -0.03" size="0.5 0.5 0.01" material="floor" contype="0" conaffinity="0"/>
    <camera name="overview" pos="0.42 -0.38 0.36" xyaxes="0.7 0.714 0 -0.33 0.32 0.89"/>
    <camera name="front" pos="0.08 -0.45 0.12" xyaxes="1 0 0 0 0 1"/>
  </worldbody>
</mujoco>
