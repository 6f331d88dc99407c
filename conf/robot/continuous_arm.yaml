# @package _global_
# Data-only robot: a 6-joint arm logged continuously (joint commands, angles and torques), the
# log cut into cycles by its motion (data map `continuous`). Pipeline spc_data: io.acquire,
# spc.baseline, spc.detect.
defaults:
  - /data: continuous
  - override /pipeline: spc_data
  - _self_

robot:
  name: continuous_arm
  unit: null  # the asset id of one robot of this type: robot.unit=<id>
  channels: [q_cmd_1, q_cmd_2, q_cmd_3, q_cmd_4, q_cmd_5, q_cmd_6,
             q_fb_1, q_fb_2, q_fb_3, q_fb_4, q_fb_5, q_fb_6,
             tau_fb_1, tau_fb_2, tau_fb_3, tau_fb_4, tau_fb_5, tau_fb_6]
  classes: [normal, normal_later, worn]
