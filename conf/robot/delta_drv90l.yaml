# @package _global_
# Delta Electronics DRV90L 6-axis arm (paper 001). Geometry of the public DRV90L description;
# masses, inertias, limits and transmissions are assumptions:
# - link masses 6.0 / 5.0 / 3.0 / 2.0 / 0.8 / 0.5 kg (tool included in link 6), solid cylinders
#   along each segment, com at mid-segment; tool point 0.08 m past joint 6;
# - gear ratios 100/100/80/60/50/50, rotor inertias 4e-5/4e-5/1.5e-5/5e-6/5e-6/5e-6 kg m^2;
# - joints 5 and 6 are driven by timing belts (motor -> link spring-damper, belt mode of joint 5
#   about 71 Hz at home, 41 Hz with belt_looseness_j5); joints 1-4 rigid (harmonic drives);
# - encoders on the motor side (q_fb is the motor angle in link units), 6 motor currents scaled
#   to link torque, one single-axis accelerometer (tool z), 6 ms sampling.
#   joint friction Coulomb + viscous; servo PD on the motor angle + inverse-dynamics feedforward.
defaults:
  - /task: delta_pick_place
  - /task@acquire.evaluation.task: delta_evaluation
  # paper 001 §4.3 classes (stage paper_evaluate): diagnostic operations of joint 5 per fault
  - /fault@acquire.diagnostic.classes.normal: none
  - /fault@acquire.diagnostic.classes.friction_j5: friction_j5
  - /fault@acquire.diagnostic.classes.belt_looseness_j5: belt_looseness_j5
  - /sensors: delta_drv90l
  - override /pipeline: spc
  - override /fault: friction_j5
  # diagnosis: features of the swept joint relative to the unit's commissioning operations,
  # a calibrated random forest trained on the fleet (fleet=default; fleet=small for tests)
  - override /features: sweep_relative
  - override /classifier: random_forest
  # default judge: the paper's Xbar chart and rules, centre following slow drift (README, SPC)
  - override /spc: paper_ewma
  - _self_

robot:
  name: delta_drv90l
  unit: null  # the asset id of one robot of this type: robot.unit=<id>
  planar: false
  gravity: [0.0, 0.0, -9.81]
  tool: [0.08, 0.0, 0.0]
  payload: 0.0
  joints:
    - {name: j1, offset: [0.0, 0.0, 0.226], axis: [0, 0, 1], mass: 6.0, radius: 0.07,
       limits_deg: [-170, 170], repeatability_deg: 0.005, gear_ratio: 100, motor_inertia: 4.0e-5,
       friction: {coulomb: 1.0, viscous: 1.5}, torque_limit: 300}
    - {name: j2, offset: [0.025, 0.0, 0.148], axis: [0, 1, 0], mass: 5.0, radius: 0.06,
       limits_deg: [-125, 85], repeatability_deg: 0.005, gear_ratio: 100, motor_inertia: 4.0e-5,
       friction: {coulomb: 1.0, viscous: 1.5}, torque_limit: 300}
    - {name: j3, offset: [0.0, 0.0, 0.44], axis: [0, 1, 0], mass: 3.0, radius: 0.05,
       limits_deg: [-55, 185], repeatability_deg: 0.005, gear_ratio: 80, motor_inertia: 1.5e-5,
       friction: {coulomb: 0.6, viscous: 0.8}, torque_limit: 150}
    - {name: j4, offset: [0.145, 0.0, 0.04], axis: [1, 0, 0], mass: 2.0, radius: 0.04,
       limits_deg: [-190, 190], repeatability_deg: 0.005, gear_ratio: 60, motor_inertia: 5.0e-6,
       friction: {coulomb: 0.2, viscous: 0.2}, torque_limit: 40}
    - {name: j5, offset: [0.29, 0.0, 0.0], axis: [0, 1, 0], mass: 0.8, radius: 0.035,
       limits_deg: [-120, 120], repeatability_deg: 0.005, gear_ratio: 50, motor_inertia: 5.0e-6,
       friction: {coulomb: 0.2, viscous: 0.3}, torque_limit: 25,
       belt: {stiffness: 900.0, damping: 0.25, slack_torque: 12.0, bearing_friction: 0.1}}
    - {name: j6, offset: [0.064, 0.0, 0.0], axis: [1, 0, 0], mass: 0.5, radius: 0.03,
       limits_deg: [-360, 360], repeatability_deg: 0.005, gear_ratio: 50, motor_inertia: 5.0e-6,
       friction: {coulomb: 0.05, viscous: 0.05}, torque_limit: 15,
       belt: {stiffness: 400.0, damping: 0.1}}
  controller: {bandwidth_hz: [8.0, 8.0, 10.0, 15.0, 15.0, 15.0], damping_ratio: 1.0, feedforward: inverse_dynamics}
  twin: {timestep: 0.0005, torque_ripple: {fraction: 0.005, periods: 24}}

acquire:
  diagnostic: {joints: [5]}
