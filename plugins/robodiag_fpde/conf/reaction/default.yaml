# The FPDE fault reaction policy: one action per fault class.
defaults:
  - policy
  - _self_
