# Paper 001's faster reaction: the cycle split into three sub-tasks, each alarmed on its own.
defaults:
  - default
  - _self_
segments: 3
