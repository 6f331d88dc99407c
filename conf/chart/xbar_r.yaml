# Xbar-R chart with time-varying limits; sample groups of n consecutive projected values.
name: xbar_r
n: 5   # 2..10
