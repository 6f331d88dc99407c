# loose joint-5 timing belt (paper 001): stiffness / 3 and a +-2 mrad dead band
faults:
  - {name: belt_looseness, joint: 5, severity: 2.0, backlash: 0.001, onset: 0.0, duration: null}
