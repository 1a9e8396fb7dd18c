<!-- Human embodiment: two floating (mocap) hands with forearms, visual only; grasping is
     implicit (see viperx_env.py). The palm centre is the body origin, the fingers curl
     forward and down; the pinch point lies 0.035 m below the palm centre. -->
<body name="hand_left" mocap="true" pos="0.25 {base_y} 0.95">
  <geom name="hand_left_palm" type="box" size="0.045 0.04 0.012" pos="0 0 0.0" rgba="0.87 0.68 0.55 1" contype="0" conaffinity="0"/>
  <geom name="hand_left_finger0" type="capsule" fromto="0.04 -0.03 -0.005 0.06 -0.03 -0.035" size="0.009" rgba="0.85 0.66 0.53 1" contype="0" conaffinity="0"/>
  <geom name="hand_left_finger1" type="capsule" fromto="0.04 -0.01 -0.005 0.06 -0.01 -0.035" size="0.009" rgba="0.85 0.66 0.53 1" contype="0" conaffinity="0"/>
  <geom name="hand_left_finger2" type="capsule" fromto="0.04 0.01 -0.005 0.06 0.01 -0.035" size="0.009" rgba="0.85 0.66 0.53 1" contype="0" conaffinity="0"/>
  <geom name="hand_left_finger3" type="capsule" fromto="0.04 0.03 -0.005 0.06 0.03 -0.035" size="0.009" rgba="0.85 0.66 0.53 1" contype="0" conaffinity="0"/>
  <geom name="hand_left_thumb" type="capsule" fromto="0.0 0.04 -0.005 0.02 0.045 -0.035" size="0.01" rgba="0.85 0.66 0.53 1" contype="0" conaffinity="0"/>
  <geom name="hand_left_forearm" type="capsule" fromto="-0.04 0 0.005 -0.30 0.05 0.10" size="0.03" rgba="0.85 0.66 0.53 1" contype="0" conaffinity="0"/>
  <geom name="hand_left_sleeve" type="capsule" fromto="-0.20 0.035 0.065 -0.45 0.09 0.16" size="0.038" rgba="0.2 0.3 0.55 1" contype="0" conaffinity="0"/>
</body>
<body name="hand_right" mocap="true" pos="0.25 -{base_y} 0.95">
  <geom name="hand_right_palm" type="box" size="0.045 0.04 0.012" pos="0 0 0.0" rgba="0.87 0.68 0.55 1" contype="0" conaffinity="0"/>
  <geom name="hand_right_finger0" type="capsule" fromto="0.04 -0.03 -0.005 0.06 -0.03 -0.035" size="0.009" rgba="0.85 0.66 0.53 1" contype="0" conaffinity="0"/>
  <geom name="hand_right_finger1" type="capsule" fromto="0.04 -0.01 -0.005 0.06 -0.01 -0.035" size="0.009" rgba="0.85 0.66 0.53 1" contype="0" conaffinity="0"/>
  <geom name="hand_right_finger2" type="capsule" fromto="0.04 0.01 -0.005 0.06 0.01 -0.035" size="0.009" rgba="0.85 0.66 0.53 1" contype="0" conaffinity="0"/>
  <geom name="hand_right_finger3" type="capsule" fromto="0.04 0.03 -0.005 0.06 0.03 -0.035" size="0.009" rgba="0.85 0.66 0.53 1" contype="0" conaffinity="0"/>
  <geom name="hand_right_thumb" type="capsule" fromto="0.0 -0.04 -0.005 0.02 -0.045 -0.035" size="0.01" rgba="0.85 0.66 0.53 1" contype="0" conaffinity="0"/>
  <geom name="hand_right_forearm" type="capsule" fromto="-0.04 0 0.005 -0.30 -0.05 0.10" size="0.03" rgba="0.85 0.66 0.53 1" contype="0" conaffinity="0"/>
  <geom name="hand_right_sleeve" type="capsule" fromto="-0.20 -0.035 0.065 -0.45 -0.09 0.16" size="0.038" rgba="0.2 0.3 0.55 1" contype="0" conaffinity="0"/>
</body>
