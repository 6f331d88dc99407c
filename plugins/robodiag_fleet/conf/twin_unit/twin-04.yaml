# @package _global_
# twin unit twin-04 of the demonstration fleet: its own manufacturing draw (acquire.seed 104),
# joint-2 friction up (Coulomb + viscous x2)
defaults:
  - override /fault: none
  - _self_
robot:
  unit: twin-04
acquire:
  seed: 104
fault:
  faults: [{name: friction, joint: 2, severity: 1.0}]
