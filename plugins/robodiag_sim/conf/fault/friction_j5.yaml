# increased joint-5 friction (lack of lubrication, paper 001): Coulomb + viscous x3
faults:
  - {name: friction, joint: 5, severity: 2.0, onset: 0.0, duration: null}
