# @package _global_
# twin unit twin-01 of the demonstration fleet: its own manufacturing draw (acquire.seed 101),
# healthy
defaults:
  - override /fault: none
  - _self_
robot:
  unit: twin-01
acquire:
  seed: 101
