# FPDE interval filter: N intervals; an interval is faulty when the ratio of its samples
# within bounds, Pr_j, is below lambda (1 in the paper's algorithm: any sample outside).
name: interval
n_intervals: 20
threshold: 1.0
