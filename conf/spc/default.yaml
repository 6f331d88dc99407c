# spc.detect settings: the paper's judge (Xbar chart + the rule set's warning thresholds).
judge: xbar_r          # xbar_r | t2_spe | any
segments: null         # null | number of equal sub-tasks | [[start, stop], ...] sample ranges
scale_thresholds: true # thresholds scale with a segment's share of the cycle
alpha: 0.999           # confidence of the T2 and SPE limits
t2_threshold: 50       # samples beyond the T2 limit that raise an alarm (judge t2_spe / any)
spe_threshold: 50      # samples beyond the SPE limit that raise an alarm (judge t2_spe / any)
plot_cycles: 12        # cycles drawn per chart
