# Features of the swept joint of each diagnostic operation, relative to the same unit's own
# commissioning operations of that joint (the model learns the change, not the unit): the
# extractor's defaults, with the bands of the belt and friction lines.
defaults:
  - sweep_features  # the component with its own defaults
  - _self_
bands_hz: [[20.0, 45.0], [45.0, 80.0]]
sample_time: ${acquire.evaluation.task.sample_time}
