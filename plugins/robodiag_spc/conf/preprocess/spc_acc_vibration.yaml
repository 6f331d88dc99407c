# Accelerometer chart (beyond the paper): no joint channels, only acc_z and its vibration channel
# vib_acc_z (rolling RMS of acc_z band-passed to 20-50 Hz). Meant to run beside the paper's
# 19-channel chart: on the twin a loose joint-5 belt barely moves the motor-side errors but
# rings the ~41 Hz belt mode at the tool. See docs/results.md, belt looseness.
defaults:
  - spc_vibration
  - _self_
joints: []
