# @package _global_
# twin unit twin-10 of the demonstration fleet: its own manufacturing draw (acquire.seed 110),
# healthy
defaults:
  - override /fault: none
  - _self_
robot:
  unit: twin-10
acquire:
  seed: 110
