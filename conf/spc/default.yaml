# spc.detect settings. The default judge is Hotelling T2 / SPE on the PCA model: on the twin,
# the paper's one-component Xbar chart with A2*Rbar limits alarms on normal cycles too (their
# cycle-to-cycle spread is ~3x A2*Rbar/3); see spc=paper and the README's SPC results.
judge: t2_spe          # xbar_r (paper 001) | t2_spe | any
segments: null         # null | number of equal sub-tasks | [[start, stop], ...] sample ranges
scale_thresholds: true # thresholds scale with a segment's share of the cycle
alpha: 0.999           # confidence of the T2 and SPE limits
t2_threshold: 300      # samples beyond the T2 limit in a cycle that raise an alarm
spe_threshold: 300     # samples beyond the SPE limit in a cycle that raise an alarm
plot_cycles: 12        # cycles drawn per chart
