# @package _global_
# twin unit twin-03 of the demonstration fleet: its own manufacturing draw (acquire.seed 103),
# healthy
defaults:
  - override /fault: none
  - _self_
robot:
  unit: twin-03
acquire:
  seed: 103
