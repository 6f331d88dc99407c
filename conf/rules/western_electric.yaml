# Western Electric rules 1-4 (3 sigma; 2 of 3 beyond 2 sigma; 4 of 5 beyond 1 sigma; 8 on one side).
name: western_electric
k2: 2
m2: 3
k3: 4
m3: 5
k4: 8
thresholds: {rule1: 50, rule2: 100, rule3: 300}
