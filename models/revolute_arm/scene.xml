<!-- Scene for renders: the revolute arm, a floor, lights and named cameras. -->
<mujoco model="revolute_arm_scene">
  <include file="revolute_arm.xml"/>
  <visual>
    <global offwidth="1280" offheight="960"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5"/>
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" width="256" height="256" rgb1="0.92 0.92 0.92" rgb2="0.82 0.82 0.84"/>
    <material name="floor" texture="grid" texrepeat="8 8"/>
  </asset>
  <worldbody>
    <light name="key" pos="0.6 -0.8 1.2" dir="-0.4 0.6 -0.7" diffuse="0.6 0.6 0.6"/>
    <geom name="floor" type="plane" pos="0 0 -0.02" size="1 1 0.01" material="floor" contype="0" conaffinity="0"/>
    <camera name="overview" pos="1.7 -1.7 1.3" xyaxes="0.7255 0.6882 0.0102 -0.2545 0.2545 0.933"/>
    <camera name="side" pos="0.25 -2.0 0.45" xyaxes="1 0 0 0 0 1"/>
  </worldbody>
</mujoco>
