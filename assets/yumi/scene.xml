<!--
  Standalone viewer scene for our ABB YuMi: the robot standing on a table, floor, lights.
  `yumi_body` sits at this file's origin, so the table top is 0.1 m below it (the URDF's
  world_joint). This is a look-and-try scene (`python -m mujoco.viewer --mjcf scene.xml`);
  the packaging cell is built in hrc_sim/scene.py from hrc_sim/layout.py.
-->
<mujoco model="yumi scene">
  <include file="yumi.xml"/>

  <statistic center="0.25 0 0.15" extent="1.0"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <rgba haze="0.15 0.25 0.35 1"/>
    <global azimuth="150" elevation="-25" offwidth="1280" offheight="960"/>
  </visual>

  <asset>
    <texture name="scene_skybox" type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7"
             rgb2="0 0 0" width="512" height="3072"/>
    <texture name="scene_groundplane" type="2d" builtin="checker" mark="edge"
             rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="scene_groundplane" texture="scene_groundplane" texuniform="true"
              texrepeat="5 5" reflectance="0.2"/>
    <material name="scene_table" rgba="0.55 0.42 0.30 1" specular="0.1"/>
    <material name="scene_table_leg" rgba="0.25 0.25 0.27 1"/>
  </asset>

  <worldbody>
    <light name="scene_sun" pos="0.5 0 2.0" dir="0 0 -1" directional="true"/>
    <light name="scene_spot" pos="1.2 -0.8 1.2" dir="-1 0.7 -0.9" diffuse="0.4 0.4 0.4"/>
    <geom name="scene_floor" type="plane" pos="0 0 -0.85" size="0 0 0.05"
          material="scene_groundplane"/>
    <!-- Table: 1.1 x 1.5 m top, 0.75 m high, its top 0.1 m below yumi_body. -->
    <geom name="scene_table_top" type="box" pos="0.2 0 -0.12" size="0.55 0.75 0.02"
          material="scene_table"/>
    <geom name="scene_table_leg_1" type="box" pos="0.7 0.7 -0.485" size="0.025 0.025 0.345"
          material="scene_table_leg" contype="0" conaffinity="0"/>
    <geom name="scene_table_leg_2" type="box" pos="0.7 -0.7 -0.485" size="0.025 0.025 0.345"
          material="scene_table_leg" contype="0" conaffinity="0"/>
    <geom name="scene_table_leg_3" type="box" pos="-0.3 0.7 -0.485" size="0.025 0.025 0.345"
          material="scene_table_leg" contype="0" conaffinity="0"/>
    <geom name="scene_table_leg_4" type="box" pos="-0.3 -0.7 -0.485" size="0.025 0.025 0.345"
          material="scene_table_leg" contype="0" conaffinity="0"/>
    <camera name="scene_front" pos="1.5 -0.9 0.6" xyaxes="0.5 0.866 0 -0.3 0.17 0.94"/>
  </worldbody>
</mujoco>
