# A continuous log of repeated moves (one row per time stamp, no cycle column), cut into cycles
# by the motion itself: a cycle starts where joint motion leaves the low end of its travel
# (the joint of largest travel, commanded angles). One label column gives each stretch its
# condition; the normal stretch is the reference, the others are judged.
name: csv
path: continuous.csv
time: time
label: condition
normal: [normal]
recordings: others
cycles:
  by: motion          # column | time | motion
  min_length: 1.0     # s: shorter pieces (the rest before the first move) are set aside
  length_tolerance: 0.2
  shape_tolerance: 0.1
channels:
  - {column: "q_cmd_{j}", joints: [1, 2, 3, 4, 5, 6], kind: q_cmd, unit: rad}
  - {column: "q_fb_{j}", joints: [1, 2, 3, 4, 5, 6], kind: q_fb, unit: rad}
  - {column: "tau_{j}", joints: [1, 2, 3, 4, 5, 6], kind: tau_fb, unit: N*m}
