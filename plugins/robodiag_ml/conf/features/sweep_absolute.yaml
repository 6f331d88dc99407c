# The same features as sweep_relative, absolute (no unit baseline): for comparison.
defaults:
  - sweep_features  # the component with its own defaults
  - _self_
reference: absolute
bands_hz: [[20.0, 45.0], [45.0, 80.0]]
sample_time: ${acquire.evaluation.task.sample_time}
