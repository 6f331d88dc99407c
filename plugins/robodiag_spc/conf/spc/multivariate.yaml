# Beyond the paper: alarm on the Xbar rules or on Hotelling T2 / SPE of the same PCA model.
defaults:
  - default
  - _self_
judge: any
