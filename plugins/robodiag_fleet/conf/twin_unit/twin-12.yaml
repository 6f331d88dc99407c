# @package _global_
# twin unit twin-12 of the demonstration fleet: its own manufacturing draw (acquire.seed 112),
# healthy
defaults:
  - override /fault: none
  - _self_
robot:
  unit: twin-12
acquire:
  seed: 112
