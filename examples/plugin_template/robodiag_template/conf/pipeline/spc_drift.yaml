# The spc pipeline plus the template's drift stage: a pipeline extends another through its
# defaults list; `stages` and `follow_ups` merge onto the extended pipeline's.
defaults:
  - spc
  - _self_
name: spc_drift
description: the spc pipeline plus the tracking-error drift stage of robodiag-plugin-template
stages:
  drift: template.drift
