# @package _global_
# Data-only robot: the Yaskawa 6-axis arm of the voraus-AD data set (Brockmann et al.), logged
# at about 100 Hz by its voraus controller. No kinematic description: the SPC pipeline on real
# data (pipeline spc_data: io.acquire, spc.baseline, spc.detect) runs on it; stages that need a
# robot model (the twin, FPDE) say so. The data (CC BY-NC-SA 4.0) is not shipped: see
# conf/data/voraus.yaml for where it is read from.
defaults:
  - /data: voraus
  - override /pipeline: spc_data
  - _self_

robot:
  name: voraus_yaskawa
  unit: null  # the asset id of one robot of this type: robot.unit=<id>
  channels: [q_cmd_1, q_cmd_2, q_cmd_3, q_cmd_4, q_cmd_5, q_cmd_6,
             q_fb_1, q_fb_2, q_fb_3, q_fb_4, q_fb_5, q_fb_6,
             tau_fb_1, tau_fb_2, tau_fb_3, tau_fb_4, tau_fb_5, tau_fb_6]
  classes: [NORMAL_OPERATION, AXIS_FRICTION]
