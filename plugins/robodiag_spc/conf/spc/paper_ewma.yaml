# The default judge of +robot=delta_drv90l: paper 001's judge (spc=paper: the Xbar chart with its
# rules 1, 5, 6, 8 and thresholds 50/100/300/200), its centre line following slow drift (gearbox
# warm-up) with λ 0.1 over the cycles it does not alarm. spc=paper keeps the fixed centre.
defaults:
  - paper
  - _self_
center_ewma: 0.1
