# The continuous log of map `continuous` as many controllers write it: measured joint angles
# and motor currents only (no command, no torque). The torque constants make tau_fb from the
# currents; the normal cycles' aligned mean motion stands in for the command.
defaults:
  - continuous
  - _self_

stand_ins: {tau_fb: current, q_cmd: reference}
channels:
  - {column: "q_fb_{j}", joints: [1, 2, 3, 4, 5, 6], kind: q_fb, unit: rad}
  - {column: "cur_1", kind: current, joint: 1, unit: A, torque_constant: 0.9}
  - {column: "cur_2", kind: current, joint: 2, unit: A, torque_constant: 1.1}
  - {column: "cur_3", kind: current, joint: 3, unit: A, torque_constant: 0.8}
  - {column: "cur_4", kind: current, joint: 4, unit: A, torque_constant: 0.3}
  - {column: "cur_5", kind: current, joint: 5, unit: A, torque_constant: 0.3}
  - {column: "cur_6", kind: current, joint: 6, unit: A, torque_constant: 0.2}
