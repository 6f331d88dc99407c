# FPDE dynamic bounds: envelope of the closed-loop response (PD + feedforward controller of
# robot.controller, Pinocchio ABA) and of the inverse-dynamics torque over the interval box of
# link masses, lengths and friction (nominal, the 8 corners, plus `samples` random points),
# widened by the joint repeatability and the noise floors below.
name: dynamic
mass_tolerance: 0.05      # relative
length_tolerance: 0.005   # relative
friction_tolerance: 0.5   # relative
samples: 0
seed: 0
repeatability_factor: 1.1111111111111112
ee_floor: 0.01             # m
ee_velocity_floor: 0.02    # m/s
joint_velocity_floor: 0.02 # rad/s
torque_floor: 0.05         # N*m
