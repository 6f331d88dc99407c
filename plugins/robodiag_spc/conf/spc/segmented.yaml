# Paper 001's faster reaction: the cycle split into three sub-tasks, each alarmed on its own.
defaults:
  - default
  - _self_
# Per-sample T2/SPE judge: segments apply to it (the batch-level mpca judge sees whole cycles).
judge: t2_spe
segments: 3
