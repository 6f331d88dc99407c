# @package _global_
# Beagle 2 lander arm, simplified to a planar 3R arm (paper 000, Liu & Coghill 2005).
# Assumptions (not in the paper, chosen to match its "reach about 1 m, arm mass 2.4 kg"):
# - the arm moves in the vertical x-y plane, joint axes along z, Mars gravity 3.71 m/s^2 along -y;
# - link lengths 0.40 / 0.35 / 0.25 m (reach 1.0 m), link masses 1.0 / 0.8 / 0.6 kg (2.4 kg),
#   solid cylinders of radius 2.5 / 2.0 / 1.5 cm, com at mid-link;
# - harmonic-drive joints: gear ratio 100, rotor inertia 1e-6 kg m^2 (armature 0.01 kg m^2),
#   small Coulomb + viscous friction, rigid transmission (no belt);
# - joint repeatability from the paper's Table 1; the FPDE end-effector observation comes from
#   a camera (ee_x, ee_y, ee_vx, ee_vy channels in sensors/beagle2).
defaults:
  - /task: beagle2_deploy
  - /sensors: beagle2
  - override /pipeline: fpde
  - override /fault: beagle2_case_study
  - _self_

robot:
  name: beagle2
  unit: null  # the asset id of one robot of this type: robot.unit=<id>
  planar: true
  gravity: [0.0, -3.71, 0.0]
  tool: [0.25, 0.0, 0.0]
  payload: 0.0
  joints:
    - {name: shoulder, offset: [0.0, 0.0, 0.0], axis: [0, 0, 1], mass: 1.0, radius: 0.025,
       limits_deg: [-180, 180], repeatability_deg: 1.10422, gear_ratio: 100, motor_inertia: 1.0e-6,
       friction: {coulomb: 0.02, viscous: 0.01}, torque_limit: 40}
    - {name: elbow, offset: [0.40, 0.0, 0.0], axis: [0, 0, 1], mass: 0.8, radius: 0.02,
       limits_deg: [-170, 170], repeatability_deg: 0.637987, gear_ratio: 100, motor_inertia: 1.0e-6,
       friction: {coulomb: 0.02, viscous: 0.01}, torque_limit: 25}
    - {name: wrist, offset: [0.35, 0.0, 0.0], axis: [0, 0, 1], mass: 0.6, radius: 0.015,
       limits_deg: [-170, 170], repeatability_deg: 0.756872, gear_ratio: 100, motor_inertia: 1.0e-6,
       friction: {coulomb: 0.01, viscous: 0.005}, torque_limit: 10}
  # joint servo: PD on the motor-side angle + inverse-dynamics feedforward of the planned motion;
  # gains from a closed-loop bandwidth on the home-pose inertia (kp = M w^2, kd = 2 zeta w M)
  controller: {bandwidth_hz: 6.0, damping_ratio: 1.0, feedforward: inverse_dynamics}
  # twin: physics step; the variation model (robot_spread, drift) keeps the sim plugin's defaults
  twin: {timestep: 0.0005}

acquire:
  cycles: 1
  reference_cycles: 10
