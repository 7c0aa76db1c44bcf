<!-- Agilino on a flat floor, with lights and named cameras for renders (seed 004). -->
<mujoco model="agv_scene">
  <include file="agv.xml"/>
  <visual>
    <global offwidth="640" offheight="480"/>
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.85 0.85 0.85" rgb2="0.7 0.7 0.7" width="300" height="300"/>
    <material name="floor" texture="grid" texrepeat="8 8"/>
  </asset>
  <worldbody>
    <light name="key" pos="0 0 6" dir="0 0 -1" directional="true"/>
    <!-- floor contact as stiff as the wheels (the skids override it by priority) -->
    <geom name="floor" type="plane" size="10 10 0.1" material="floor" condim="3" friction="1.0 0.005 0.0001" solref="0.004 1"/>
    <camera name="overview" pos="0.75 -4.5 4.0" xyaxes="1 0 0 0 0.66 0.75"/>
    <camera name="follow" mode="trackcom" target="chassis" pos="0 -2.5 1.5" xyaxes="1 0 0 0 0.5 0.87"/>
  </worldbody>
  <keyframe>
    <!-- at rest on the floor: wheel axles 0.1 m up (wheel radius), logic centre at the origin -->
    <key name="home" qpos="0 0 0.1 1 0 0 0 0 0"/>
  </keyframe>
</mujoco>
