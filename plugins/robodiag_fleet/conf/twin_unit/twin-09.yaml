# @package _global_
# twin unit twin-09 of the demonstration fleet: its own manufacturing draw (acquire.seed 109),
# healthy
defaults:
  - override /fault: none
  - _self_
robot:
  unit: twin-09
acquire:
  seed: 109
