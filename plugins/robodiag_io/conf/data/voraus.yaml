# voraus-AD excerpt (Brockmann et al., IEEE T-RO; CC BY-NC-SA 4.0: NOT shipped with robodiag):
# a Yaskawa 6-axis arm on a voraus controller doing pick-and-place, about 100 Hz, 4 runs of
# about 1 s (column `sample`). `category` 12 is NORMAL_OPERATION, 0 is AXIS_FRICTION.
# It is read from ../shared/data/ (relative to the directory you run robodiag from); set
# data.path=... for another place. The time stamps jitter around 10.07 ms and two runs start
# one sample late, so the runs are resampled onto 10 ms and trimmed to the shortest (99).
# The SPC channels need q_cmd, q_fb and tau_fb per joint (acceleration: none in this data).
name: parquet
path: ../shared/data/voraus_ad_excerpt/test.parquet
run: sample
label: category
time: time
time_unit: s
sample_time: 0.01
classes: {0: AXIS_FRICTION, 12: NORMAL_OPERATION}
normal: [NORMAL_OPERATION]
recordings: others      # io.acquire: the runs detect judges (others | all | [classes])
channels:
  - {column: "target_position_{j}", joints: [1, 2, 3, 4, 5, 6], kind: q_cmd, unit: rad}
  - {column: "joint_position_{j}", joints: [1, 2, 3, 4, 5, 6], kind: q_fb, unit: rad}
  - {column: "target_velocity_{j}", joints: [1, 2, 3, 4, 5, 6], kind: qd_cmd, unit: rad/s}
  - {column: "joint_velocity_{j}", joints: [1, 2, 3, 4, 5, 6], kind: qd_fb, unit: rad/s}
  - {column: "target_torque_{j}", joints: [1, 2, 3, 4, 5, 6], kind: tau_cmd, unit: N*m}
  - {column: "motor_torque_{j}", joints: [1, 2, 3, 4, 5, 6], kind: tau_fb, unit: N*m}
  - {column: "motor_iq_{j}", joints: [1, 2, 3, 4, 5, 6], kind: current, unit: A}
