# @package _global_
defaults:
  - override /pipeline: toy
  - override /rules: toy_rules
  - _self_
robot:
  name: toy
ext:
  toy:
    n: 4
    limit: 100.0
    sleep: 0.0
