# robodiag root config. `robot` and `stage` are not in the defaults: add them with
# `+robot=<name> +stage=<name>`. Each swappable part is a config group.
defaults:
  - robodiag_schema
  - pipeline: none
  - tracking: sqlite
  # the digital twin: a robot config overrides these with its own defaults
  - fault: none
  - acquire: default
  # FPDE (pipeline fpde)
  - bounds: kinematic
  - filter: interval
  - fpde: default
  - reaction: default
  - scenarios: default
  # SPC detection (pipeline spc)
  - preprocess: spc_channels
  - projection: pca
  - chart: xbar_r
  - rules: nelson
  - spc: default
  # health evaluation (pipeline spc)
  - fuzzy: rhi_mamdani
  - health: default
  # diagnosis (pipeline spc): features, classifier, train / evaluate / diagnose settings
  - features: channel_stats
  - classifier: svm_ovo
  - train: default
  - evaluate: default
  - diagnose: default
  - _self_

# when health evaluation is due (pipeline follow_ups): the robot's operating-hours counter
schedule:
  work_hours: 0.0
  health_every_work_hours: 500.0

force: false          # recompute stage results even when a finished run has the same fingerprint
fail_on_fault: false  # exit code 3 when a judging stage detects a fault
quiet: false

hydra:
  run:
    dir: outputs/runs/${now:%Y-%m-%d_%H-%M-%S-%f}
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d_%H-%M-%S-%f}
    subdir: ${hydra.job.num}
  job:
    chdir: false
  callbacks:
    robodiag_store:
      _target_: robodiag.tracking.MultirunStoreSetup
