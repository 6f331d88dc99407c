# Xbar-R chart with time-varying limits; sample groups of n consecutive projected values.
name: xbar_r
n: 5            # 2..10
sigma: range    # paper 001: zone sigma A2*Rbar/3; `cycles`: spread of the reference cycles
smooth: 25      # groups over which the between-cycle variance is averaged (sigma: cycles)
