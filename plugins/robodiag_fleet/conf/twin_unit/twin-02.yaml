# @package _global_
# twin unit twin-02 of the demonstration fleet: its own manufacturing draw (acquire.seed 102),
# healthy
defaults:
  - override /fault: none
  - _self_
robot:
  unit: twin-02
acquire:
  seed: 102
