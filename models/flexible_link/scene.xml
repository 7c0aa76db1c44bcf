<!-- Scene for renders: the flexible link, a floor, a light and a named side camera (x-z plane). -->
<mujoco model="flexible_link_scene">
  <include file="flexible_link.xml"/>
  <visual>
    <global offwidth="1280" offheight="960"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5"/>
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" width="256" height="256" rgb1="0.92 0.92 0.92" rgb2="0.82 0.82 0.84"/>
    <material name="floor" texture="grid" texrepeat="8 8"/>
  </asset>
  <worldbody>
    <light name="key" pos="0.5 -2 3" dir="0 0.6 -0.8" diffuse="0.6 0.6 0.6"/>
    <geom name="floor" type="plane" pos="0 0 0" size="2 2 0.01" material="floor" contype="0" conaffinity="0"/>
    <camera name="side" pos="0.45 -3.0 1.4" xyaxes="1 0 0 0 0 1"/>
  </worldbody>
</mujoco>
