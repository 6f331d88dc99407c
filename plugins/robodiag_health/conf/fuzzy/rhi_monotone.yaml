# Robot health index RHI(RAEI, RTI), the default: the rule base of paper 001's Table 1 with a
# defuzzification under which RHI never rises when RAEI or RTI falls.
#
# Product AND; each rule's firing strength weighs the centroid of its output set (weighted
# average). Each input's sets form a partition (memberships sum to 1, only neighbours
# overlap) and Table 1 never lowers the output when an input rises, so RHI interpolates the
# table between the cores of the sets: it is non-increasing as RAEI or RTI falls
# (tests/test_health_fuzzy.py checks it on a grid). The paper's own Mamdani system (min AND,
# centroid of the aggregated set) is rhi_mamdani; its surface dips where a weakly fired set
# pulls the centroid, so a bigger fault could read healthier there.
#
# Output: the four sets of rhi_mamdani (centroids 1/12, 1/3, 2/3, 11/12: the surface's
# extremes 0.08 / 0.92 of Fig. 14). Input sets, trapezoids with flat cores, chosen so that
# Table 8 comes out (0.9082, 0.9187 -> 0.9167; 0.5197, 0.0489 -> 0.1942; 0.1799, 0 -> 0.0833)
# and one fault size of the twin gets one level across robot units (docs/health.md):
# - RAEI: low up to 0.2, medium on 0.25-0.4, high from 0.85;
# - RTI tolerates a larger deviation (paper 001 §3.3): low only at 0, medium on 0.3-0.7,
#   high from 0.9.
name: rhi_mamdani
conjunction: product
defuzzification: weighted_average
resolution: 1001
inputs:
  raei:
    universe: [0.0, 1.0]
    sets:
      low: {shape: trapezoid, points: [0.0, 0.0, 0.2, 0.25]}
      medium: {shape: trapezoid, points: [0.2, 0.25, 0.4, 0.85]}
      high: {shape: trapezoid, points: [0.4, 0.85, 1.0, 1.0]}
  rti:
    universe: [0.0, 1.0]
    sets:
      low: {shape: triangle, points: [0.0, 0.0, 0.3]}
      medium: {shape: trapezoid, points: [0.0, 0.3, 0.7, 0.9]}
      high: {shape: trapezoid, points: [0.7, 0.9, 1.0, 1.0]}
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
