# Loose joint-5 timing belt (paper 001 §4.1: the tensioner screw loosened about 2 mm). A belt
# stretched about 1 mm at installation loses nearly all its pretension when the centre distance
# shrinks by 2 mm: 5 % of it is left (severity 19), and the excess length leaves a dead band of
# +-2 mrad at the link. See plugins/robodiag_sim/README.md, "Loose belt".
faults:
  - {name: belt_looseness, joint: 5, severity: 19.0, backlash: 0.002, onset: 0.0, duration: null}
