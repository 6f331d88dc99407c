# Health evaluation (paper 001 §3.3, §4.4): JAEI/JTI overlap indices and the fuzzy RHI.
# The Mamdani system itself is the `fuzzy` group (conf/fuzzy/rhi_mamdani.yaml).

# fault_detected when RHI < alarm_level. 0.5 lies between the medium- and slight-aging sets
# (centroids 1/3 and 2/3): the paper's normal robot (0.92) passes, belt looseness (0.19) and
# increasing friction (0.08) alarm.
alarm_level: 0.5

# When health runs (paper 001 Fig. 1) is the pipeline's follow-up rule (pipelines/spc.yaml) on
# the root `schedule` group: after a detection alarm the spc pipeline goes to diagnosis;
# otherwise health evaluation runs once schedule.work_hours reaches
# schedule.health_every_work_hours, or when the user asks for it (+stage=health).

# The paper's minimum numbers of evaluation operations: >= 30 original ones at start of life
# (the baseline) and >= 10 current ones, averaged.
min_original: 30
min_current: 10

# JAEI/JTI index: mean over each joint's samples of 2 Phi(-|mo - mc| / (2 sigma)).
# sigma_floor (signal units) bounds the original sigma from below; 0 is the paper's formula.
index: {name: overlap, sigma_floor: 0.0}

# Fig. 14 surface and Fig. 7 membership-function plots as PNG artifacts.
plots: true
surface_points: 51
