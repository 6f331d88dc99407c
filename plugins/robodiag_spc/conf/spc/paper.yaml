# Paper 001's judge: the Xbar chart with the rule set's warning thresholds (rules 1, 5, 6, 8).
defaults:
  - default
  - _self_
judge: xbar_r
