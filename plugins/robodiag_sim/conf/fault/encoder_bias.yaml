# joint-1 encoder reads 0.5 deg high for the whole cycle (sensor fault, physics untouched)
faults:
  - {name: encoder_bias, joint: 1, severity: 0.5, onset: 0.0, duration: null}
