# FPDE kinematic bounds (paper 000, Eq. 3): Td +- max(k|Td|, ee_floor), joints
# Qd +- max(k|Qd|, (10/9)|repeatability|), velocities Qd' +- max(k|Qd'|, floor).
# The floors keep the bounds of coordinates and speeds near zero wider than the sensor
# noise (the paper's k|.| alone collapses to zero width there).
name: kinematic
k: 0.05
repeatability_factor: 1.1111111111111112
ee_floor: 0.01             # m
ee_velocity_floor: 0.02    # m/s
joint_velocity_floor: 0.02 # rad/s
