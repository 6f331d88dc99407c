# Beagle 2 arm sensors: commanded and encoder joint angles/velocities, joint torque, and an
# end-effector observation (stereo camera) for the FPDE first-priority variables. 1 kHz.
channels:
  - {kind: q_cmd}
  - {kind: qd_cmd}
  - {kind: q_fb, noise: 2.0e-4, resolution: 1.0e-4}
  - {kind: qd_fb, noise: 2.0e-3}
  - {kind: tau_fb, noise: 0.01, resolution: 0.001}
  - {kind: ee_pos, axes: [x, y], noise: 5.0e-4}
  - {kind: ee_vel, axes: [x, y], noise: 2.0e-3}
