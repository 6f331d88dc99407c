# robodiag root config. `robot` and `stage` are not in the defaults: add them with
# `+robot=<name> +stage=<name>` (a stage of the robot's pipeline). Each swappable part is a
# config group; the plugins' groups ship inside the plugin packages (their conf/ dirs).
defaults:
  - robodiag_schema
  # tracking and every installed plugin's config groups with their default options (generated
  # from the schemas and what each plugin declares; a robot config overrides them, e.g.
  # `- override /fault: friction_j5`)
  - robodiag_plugins
  - pipeline: none
  # robodiag prints what a run says; Hydra's job log file would stay empty (app.log)
  - override hydra/job_logging: none
  - _self_

# The core's keys (schedule, force, fail_on_fault, quiet, ...) and every group's settings take
# their defaults from their schemas (`python -m robodiag --help` lists them).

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
