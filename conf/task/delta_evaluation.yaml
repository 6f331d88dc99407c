# Diagnostic / evaluation operation of paper 001: one joint at a time moves out by
# amplitude_deg at constant speed and back, the other joints locked at home_deg; the joints
# are swept in turn (acquire.evaluation.joints overrides `joints`). 6 ms samples.
name: delta_evaluation
type: joint_sweep
sample_time: 0.006
joints: [1, 2, 3, 4, 5, 6]
home_deg: [0, 10, 20, 0, -30, 0]
amplitude_deg: 20.0
speed_deg_s: 40.0
ramp: 0.1
settle: 0.2
