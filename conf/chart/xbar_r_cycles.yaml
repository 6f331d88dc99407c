# Beyond the paper: Xbar zone sigma from the spread of the reference cycles' group means at
# each time (variance averaged over 25 groups), limits centre +- 3 sigma; R chart unchanged.
name: xbar_r
n: 5
sigma: cycles
smooth: 25
