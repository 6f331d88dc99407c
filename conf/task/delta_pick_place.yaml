# Three-point pick-and-place cycle of the DRV90L (paper 001): home -> pick -> place -> third
# point -> home, minimum-jerk joint moves with dwells (gripper action), 2411 samples at 6 ms.
name: delta_pick_place
type: joint_waypoints
sample_time: 0.006
samples: 2411
waypoints_deg:
  - [0, 10, 20, 0, -30, 0]
  - [30, 35, 10, 20, -55, 30]
  - [-20, 30, 15, -15, -45, -40]
  - [-45, 15, 30, 10, -65, 20]
  - [0, 10, 20, 0, -30, 0]
start_dwell: 0.3
move_times: [2.2, 2.2, 2.2, 2.2]
dwell: 0.8
