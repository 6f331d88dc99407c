# Case study of paper 000 on the 5 s deployment motion, 20 intervals of 250 ms (interval k
# covers [(k-1) 0.25, k 0.25) s):
# - interval 2: joint-2 collision impulse (8 N m half-sine, 0.30-0.36 s);
# - interval 7: link-2 deflection, +15 % length (1.50-1.75 s);
# - interval 12: joint-1 servo fault, setpoint off by 6 deg (2.75-3.00 s);
# - intervals 16-17: joint-3 friction increase, Coulomb x3 + 1.5 N m, viscous x3 (3.75-4.25 s).
faults:
  - {name: collision, joint: 2, severity: 8.0, onset: 0.3, duration: 0.06}
  - {name: link_deflection, link: 2, severity: 0.15, onset: 1.5, duration: 0.25}
  - {name: servo_offset, joint: 1, severity: 6.0, onset: 2.75, duration: 0.25}
  - {name: friction, joint: 3, severity: 2.0, coulomb: 1.5, onset: 3.75, duration: 0.5}
