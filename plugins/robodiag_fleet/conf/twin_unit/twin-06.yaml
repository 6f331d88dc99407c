# @package _global_
# twin unit twin-06 of the demonstration fleet: its own manufacturing draw (acquire.seed 106),
# healthy
defaults:
  - override /fault: none
  - _self_
robot:
  unit: twin-06
acquire:
  seed: 106
