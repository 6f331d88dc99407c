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
# Run rule of the batch chart. The twin's normal batch SPE has a heavier tail than Box's limit
# assumes (skewness 1.4: the per-cycle friction/mass spread leaves some residual outside a
# subspace learned from 30 cycles), so single normal cycles cross the 99.9 % limit about 0.8 %
# of the time, up to 1.6x the limit. A cycle therefore alarms when it is the 2nd or later of
# consecutive cycles beyond a limit, or at once beyond 3x a limit (friction_j5 is 27x-90x).
# Chosen on development seeds 0-20 (21 references x 100 normal cycles: 0 alarms; friction
# 100 %), then judged once on held-out seeds 21-50 (README, "False alarms").
mpca_consecutive: 2        # consecutive cycles beyond a batch limit that raise an alarm
mpca_immediate_factor: 3.0 # a cycle beyond this multiple of a batch limit alarms at once (null: never)
# Upper CUSUM of the batch SPE over the cycles of a recording, on the log scale standardised by
# the reference's leave-one-out SPE: S = max(0, S + min(z - k, cap)), alarm while S > h. For a
# weak persistent fault that keeps cycles just under the limit (the loose belt: z ~ 2.5). The
# cap keeps a lone outlier (normal z up to 6.9) from reaching h. Chosen on development seeds
# 0-20 (normal: S <= 3.5, no alarm; belt: alarmed within 11 cycles in 105 of 105 runs), then
# judged once on held-out seeds 51-70 (README).
mpca_cusum_h: 8.0          # decision interval (null: no CUSUM)
mpca_cusum_k: 1.0          # reference value (standard deviations of log SPE)
mpca_cusum_cap: 3.0        # most one cycle can add
plot_cycles: 12        # cycles drawn per chart
