# Nelson rules 1-8, Minitab conventions. Warning thresholds of paper 001 (alarm when a rule's
# count in a cycle or segment exceeds it); rules not listed are counted, not alarmed.
name: nelson
k2: 9      # in a row on one side of the centre
k3: 6      # in a row increasing or decreasing
k4: 14     # in a row alternating
k5: 2      # k5 of m5 beyond 2 sigma, same side
m5: 3
k6: 4      # k6 of m6 beyond 1 sigma, same side
m6: 5
k7: 15     # in a row within 1 sigma
k8: 8      # in a row beyond 1 sigma, either side
thresholds: {rule1: 50, rule5: 100, rule6: 300, rule8: 200}
