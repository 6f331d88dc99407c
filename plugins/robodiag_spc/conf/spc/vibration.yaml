# T2 / SPE judge for the accelerometer chart (preprocess=spc_acc_vibration). Its normal cycles
# put 0 samples beyond the limits in the median and at most 36 (seed 0, 100 held-out normal
# cycles: `fault=none acquire.cycles=100 acquire.seed=0`); the thresholds are the next multiple
# of 10 above that maximum, chosen on those normal cycles only, before seeds 1 and 2 were judged.
defaults:
  - default
  - _self_
judge: t2_spe
t2_threshold: 40
spe_threshold: 40
