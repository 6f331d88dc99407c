# DRV90L sensors (paper 001): six motor encoders (angle, velocity), six motor currents scaled
# to link torque, one single-axis accelerometer on the tool (z); commanded angles/velocities
# from the controller. 6 ms sampling (the task's sample_time).
channels:
  - {kind: q_cmd}
  - {kind: qd_cmd}
  - {kind: q_fb, noise: 2.0e-5, resolution: 1.0e-5}
  - {kind: qd_fb, noise: 5.0e-4}
  - {kind: tau_fb, noise: 0.02, resolution: 0.001}
  - {kind: acc, axis: z, noise: 0.02}
