# A short session: the twin feed with the fault from cycle 3, at most 6 cycles.
defaults:
  - default
  - _self_
fault_cycle: 3
cycles: 6
