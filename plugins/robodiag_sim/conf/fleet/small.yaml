# A small fleet for tests and quick looks: 12 units, joints 2 and 5, one thermal state.
units: 12
joints: [2, 5]
start_min: [240.0]
reference: 2
severities: [0.5, 2.0]
workers: 1
