<!-- Robot embodiment: the two gym-aloha ViperX 300s trees, each inside a wrapper body that
     hangs it upside down from the crossbar and a shift body that cancels the base pose
     gym-aloha bakes into the included file, so each arm's base frame is its wrapper frame. -->
<body name="mount_left" pos="0 {base_y} {base_z}" quat="0 1 0 0">
  <body name="shift_left" pos="0.469 -0.5 0">
    <include file="{aloha_dir}/vx300s_left.xml"/>
  </body>
</body>
<body name="mount_right" pos="0 -{base_y} {base_z}" quat="0 1 0 0">
  <body name="shift_right" pos="0.469 0.5 0" euler="0 0 -3.14159265358979">
    <include file="{aloha_dir}/vx300s_right.xml"/>
  </body>
</body>
