# @package _global_
# twin unit twin-11 of the demonstration fleet: its own manufacturing draw (acquire.seed 111),
# loose joint-5 timing belt (5 % of its pretension left)
defaults:
  - override /fault: none
  - _self_
robot:
  unit: twin-11
acquire:
  seed: 111
fault:
  faults: [{name: belt_looseness, joint: 5, severity: 19.0, backlash: 0.002}]
