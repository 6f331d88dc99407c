# @package _global_
# twin unit twin-05 of the demonstration fleet: its own manufacturing draw (acquire.seed 105),
# healthy
defaults:
  - override /fault: none
  - _self_
robot:
  unit: twin-05
acquire:
  seed: 105
