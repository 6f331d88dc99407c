# Features of the swept joint of each diagnostic operation, relative to the same unit's own
# commissioning operations of that joint (the model learns the change, not the unit).
name: sweep_features
reference: relative
hf_hz: 20.0
bands_hz: [[20.0, 45.0], [45.0, 80.0]]
sample_time: ${acquire.evaluation.task.sample_time}
