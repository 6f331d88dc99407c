# Beagle 2 arm deployment motion (paper 000): the end-effector moves through four waypoints
# [x m, y m, phi deg] in the vertical plane in 5 s, sampled at 1 kHz (5000 samples, 20 FPDE
# intervals of 250 ms). Straight lines with minimum-jerk timing; IK elbow up.
name: beagle2_deploy
type: cartesian_waypoints
sample_time: 0.001
samples: 5000
elbow: up
waypoints:
  - [0.45, 0.35, 0.0]
  - [0.75, 0.25, -20.0]
  - [0.65, -0.15, -60.0]
  - [0.72, -0.30, -80.0]
start_dwell: 0.1
move_times: [1.5, 1.5, 1.5]
dwell: 0.1
