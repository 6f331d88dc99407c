# Xbar-R chart whose zone sigma is the spread of the reference cycles (not A2*Rbar/3).
defaults:
  - xbar_r
  - _self_
sigma: cycles
