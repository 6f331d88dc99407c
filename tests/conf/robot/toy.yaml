# @package _global_
defaults:
  - override /pipeline: toy
  - _self_
robot:
  name: toy
acquire:
  n: 4
  limit: 100.0
rules:
  name: toy_rules
