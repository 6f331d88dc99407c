# @package _global_
# twin unit twin-08 of the demonstration fleet: its own manufacturing draw (acquire.seed 108),
# healthy
defaults:
  - override /fault: none
  - _self_
robot:
  unit: twin-08
acquire:
  seed: 108
