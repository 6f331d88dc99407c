# robodiag root config. `robot` and `stage` are not in the defaults: add them with
# `+robot=<name> +stage=<name>` (a stage of the robot's pipeline). Each swappable part is a
# config group; the plugins' groups ship inside the plugin packages (their conf/ dirs).
defaults:
  - robodiag_schema
  # every installed plugin's config groups with their default options (generated from what
  # each plugin declares; a robot config overrides them, e.g. `- override /fault: friction_j5`)
  - robodiag_plugins
  - pipeline: none
  - tracking: sqlite
  # robodiag prints what a run says; Hydra's job log file would stay empty (app.log)
  - override hydra/job_logging: none
  - _self_

# when health evaluation is due (pipeline follow_ups): the robot's operating-hours counter
# (work_hours null: a unit's hours are added up from the store, see docs/fleet.md)
schedule:
  work_hours: null
  session_hours: 0.0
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
