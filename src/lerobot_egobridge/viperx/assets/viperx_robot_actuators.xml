<!-- Position servos; gains follow gym-aloha's task files (the arms are gravity-compensated). -->
<actuator>
  <position name="left_waist" joint="vx300s_left/waist" kp="800" ctrlrange="-3.14158 3.14158" forcerange="-150 150"/>
  <position name="left_shoulder" joint="vx300s_left/shoulder" kp="1600" ctrlrange="-1.85005 1.25664" forcerange="-300 300"/>
  <position name="left_elbow" joint="vx300s_left/elbow" kp="800" ctrlrange="-1.76278 1.6057" forcerange="-100 100"/>
  <position name="left_forearm_roll" joint="vx300s_left/forearm_roll" kp="100" ctrlrange="-3.14158 3.14158" forcerange="-100 100"/>
  <position name="left_wrist_angle" joint="vx300s_left/wrist_angle" kp="200" ctrlrange="-1.8675 2.23402"/>
  <position name="left_wrist_rotate" joint="vx300s_left/wrist_rotate" kp="100" ctrlrange="-3.14158 3.14158"/>
  <position name="left_left_finger" joint="vx300s_left/left_finger" kp="200" ctrlrange="0.021 0.057"/>
  <position name="left_right_finger" joint="vx300s_left/right_finger" kp="200" ctrlrange="-0.057 -0.021"/>
  <position name="right_waist" joint="vx300s_right/waist" kp="800" ctrlrange="-3.14158 3.14158" forcerange="-150 150"/>
  <position name="right_shoulder" joint="vx300s_right/shoulder" kp="1600" ctrlrange="-1.85005 1.25664" forcerange="-300 300"/>
  <position name="right_elbow" joint="vx300s_right/elbow" kp="800" ctrlrange="-1.76278 1.6057" forcerange="-100 100"/>
  <position name="right_forearm_roll" joint="vx300s_right/forearm_roll" kp="100" ctrlrange="-3.14158 3.14158" forcerange="-100 100"/>
  <position name="right_wrist_angle" joint="vx300s_right/wrist_angle" kp="200" ctrlrange="-1.8675 2.23402"/>
  <position name="right_wrist_rotate" joint="vx300s_right/wrist_rotate" kp="100" ctrlrange="-3.14158 3.14158"/>
  <position name="right_left_finger" joint="vx300s_right/left_finger" kp="200" ctrlrange="0.021 0.057"/>
  <position name="right_right_finger" joint="vx300s_right/right_finger" kp="200" ctrlrange="-0.057 -0.021"/>
</actuator>
