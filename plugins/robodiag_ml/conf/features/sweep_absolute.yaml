# The same features as sweep_relative, absolute (no unit baseline): for comparison.
name: sweep_features
reference: absolute
hf_hz: 20.0
bands_hz: [[20.0, 45.0], [45.0, 80.0]]
sample_time: ${acquire.evaluation.task.sample_time}
