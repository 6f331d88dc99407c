# spc.detect settings. The default judge is batch-level multiway PCA (Nomikos & MacGregor
# 1994/1995): each cycle is one point, so its limits include the twin's cycle-to-cycle spread
# (per-cycle friction and mass), which per-sample limits pooled over all cycles miss. Chosen as
# the default because on seed 0 it caught friction_j5 4/4 and raised no alarm on 100 normal
# cycles (its settings fixed a priori, before any held-out seed); see the README's MPCA section.
judge: mpca            # xbar_r (paper 001) | t2_spe (per sample) | mpca (per cycle) | any
segments: null         # null | number of equal sub-tasks | [[start, stop], ...] sample ranges
scale_thresholds: true # thresholds scale with a segment's share of the cycle
alpha: 0.999           # confidence of the per-sample T2 and SPE limits
t2_threshold: 300      # samples beyond the T2 limit in a cycle that raise an alarm
spe_threshold: 300     # samples beyond the SPE limit in a cycle that raise an alarm
mpca_explained_variance: 0.9  # batch components kept: fewest explaining 90 % (<= cycles - 2)
mpca_alpha_t2: 0.999   # confidence of the batch T2 limit (F distribution)
mpca_alpha_spe: 0.999  # confidence of the batch SPE limit (Box, leave-one-out reference SPE)
plot_cycles: 12        # cycles drawn per chart
