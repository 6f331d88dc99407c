# Robot health index RHI(RAEI, RTI): Mamdani fuzzy system of paper 001 (§3.3, Table 1, Fig. 7).
# min AND, min implication, max aggregation, centroid defuzzification.
#
# Sets are piecewise linear: {shape: triangle, points: [a, b, c]} or
# {shape: trapezoid, points: [a, b, c, d]}; feet may lie outside the universe (edge shoulders).
# Every universe must be covered (each value has membership > 0 in some set) and every rule must
# name known sets; both are checked when the system is built.
#
# The figure with the paper's sets (Fig. 7) is not legible in our copy, so the parameters are
# reconstructed from what the paper states and reports:
# - output: four triangles of half-width 0.25 peaking at 0, 1/3, 2/3 and 1. The edge sets are
#   shoulders cut by the universe, so their centroids are 1/12 and 11/12: the surface minimum and
#   maximum 0.08 / 0.92 of Fig. 14 ("because of the COA defuzzification method").
# - RAEI: low / medium / high form a partition with breakpoints 0.3, 0.55, 0.8, so the normal
#   JAEI (0.908..0.928, Table 7) are fully "high".
# - RTI "tolerates a larger deviation" than RAEI: the same partition shifted 0.3 lower
#   (breakpoints 0, 0.25, 0.5).
# With these sets Table 8 gives 0.9167, 0.1937, 0.0833 (paper: 0.92, 0.194, 0.08).
name: rhi_mamdani
resolution: 1001
inputs:
  raei:
    universe: [0.0, 1.0]
    sets:
      low: {shape: trapezoid, points: [0.0, 0.0, 0.3, 0.55]}
      medium: {shape: triangle, points: [0.3, 0.55, 0.8]}
      high: {shape: trapezoid, points: [0.55, 0.8, 1.0, 1.0]}
  rti:
    universe: [0.0, 1.0]
    sets:
      low: {shape: triangle, points: [0.0, 0.0, 0.25]}
      medium: {shape: triangle, points: [0.0, 0.25, 0.5]}
      high: {shape: trapezoid, points: [0.25, 0.5, 1.0, 1.0]}
output:
  name: rhi
  universe: [0.0, 1.0]
  sets:
    severe_aging: {shape: triangle, points: [-0.25, 0.0, 0.25]}
    medium_aging: {shape: triangle, points: [0.0833333333, 0.3333333333, 0.5833333333]}
    slight_aging: {shape: triangle, points: [0.4166666667, 0.6666666667, 0.9166666667]}
    good: {shape: triangle, points: [0.75, 1.0, 1.25]}
# Table 1 of paper 001 (rows RTI, columns RAEI).
rules:
  - {rti: low, raei: low, rhi: severe_aging}
  - {rti: low, raei: medium, rhi: severe_aging}
  - {rti: low, raei: high, rhi: medium_aging}
  - {rti: medium, raei: low, rhi: severe_aging}
  - {rti: medium, raei: medium, rhi: medium_aging}
  - {rti: medium, raei: high, rhi: slight_aging}
  - {rti: high, raei: low, rhi: medium_aging}
  - {rti: high, raei: medium, rhi: slight_aging}
  - {rti: high, raei: high, rhi: good}
