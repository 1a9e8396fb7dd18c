<!-- Bimanual ViperX 300s rig in the EgoBridge/Eve layout: world X forward, Y left, Z up.
     Two arms hang inverted from a crossbar, the ego (Aria) camera sits at the head, a table
     and the task objects sit in front. Placeholders in braces are filled by viperx_scene.py;
     gym-aloha's meshes and arm body trees are included from the installed package. -->
<mujoco model="egobridge_viperx">
  <compiler angle="radian" meshdir="{aloha_dir}" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast"/>
  {aloha_assets}
  <compiler inertiafromgeom="auto" inertiagrouprange="0 5"/>
  <visual>
    <global offwidth="{offwidth}" offheight="{offheight}"/>
    <quality shadowsize="0" offsamples="0"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5"/>
    <map znear="0.01"/>
  </visual>
  <asset>
    <texture name="floor_tex" type="2d" builtin="checker" rgb1="0.55 0.55 0.5" rgb2="0.45 0.45 0.42" width="64" height="64"/>
    <material name="floor_mat" texture="floor_tex" texrepeat="8 8"/>
    <material name="wood" rgba="0.62 0.47 0.32 1"/>
    <material name="metal" rgba="0.25 0.25 0.28 1"/>
  </asset>
  <worldbody>
    <light directional="true" pos="0 0 3" dir="0.2 0.1 -1" diffuse="0.55 0.55 0.55" castshadow="false"/>
    <light directional="true" pos="1 1 3" dir="-0.3 -0.3 -1" diffuse="0.25 0.25 0.25" castshadow="false"/>
    <geom name="floor" type="plane" size="3 3 0.1" material="floor_mat"/>
    <!-- rig: a post behind the arms and the crossbar they hang from (visual only) -->
    <geom name="rig_post" type="box" pos="-0.12 0 {post_z}" size="0.025 0.025 {post_half}" material="metal" contype="0" conaffinity="0"/>
    <geom name="rig_bar" type="box" pos="-0.02 0 {bar_z}" size="0.1 0.32 0.015" material="metal" contype="0" conaffinity="0"/>
    <!-- table: top surface at table_z -->
    <geom name="table" type="box" pos="{table_x} 0 {table_center_z}" size="{table_half_x} {table_half_y} 0.02" material="wood" friction="1 0.005 0.0001"/>
    <geom name="table_stand" type="box" pos="{table_x} 0 {stand_z}" size="0.1 0.3 {stand_half}" material="metal" contype="0" conaffinity="0"/>
    <body name="ego_mount" pos="{ego_pos}" quat="{ego_quat}">
      <camera name="ego" fovy="84" pos="0 0 0"/>
      <geom name="aria_glasses" type="box" pos="0 0 0.02" size="0.07 0.015 0.01" rgba="0.1 0.1 0.1 1" contype="0" conaffinity="0"/>
    </body>
    {embodiment_bodies}
    {task_bodies}
  </worldbody>
  {embodiment_actuators}
</mujoco>
