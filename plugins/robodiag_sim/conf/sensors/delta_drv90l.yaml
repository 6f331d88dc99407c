# DRV90L sensors (paper 001): six motor encoders (angle, velocity), six motor currents scaled
# to link torque, one single-axis accelerometer on the tool (z); commanded angles/velocities
# from the controller. 6 ms sampling (the task's sample_time).
channels:
  - {kind: q_cmd}
  - {kind: qd_cmd}
  # 20-bit motor encoders (1,280,000 counts/rev, Delta ASDA-A2 motors): one count is
  # 2 pi / (1.28e6 * gear ratio) rad at the link, below any noise a reading could show
  - {kind: q_fb, counts_per_rev: 1280000}
  - {kind: qd_fb, noise: 5.0e-4}
  - {kind: tau_fb, noise: 0.02, resolution: 0.001}
  - {kind: acc, axis: z, noise: 0.02}
