# @package _global_
# twin unit twin-07 of the demonstration fleet: its own manufacturing draw (acquire.seed 107),
# joint-3 encoder reads 0.3 deg high
defaults:
  - override /fault: none
  - _self_
robot:
  unit: twin-07
acquire:
  seed: 107
fault:
  faults: [{name: encoder_bias, joint: 3, severity: 0.3}]
