# FPDE engine settings (paper 000).
axes: [x, y]          # end-effector coordinates judged first (first-priority variables)
ee_source: auto       # auto: ee_* channels if recorded, else FK of the joint sensors;
                      # measured: require ee_* channels; model: always FK (no link reasoning)
gripper_windows: []   # [[start_s, end_s], ...]: intervals overlapping them are not judged
sensor_check:
  name: plausibility
  stuck_window: 100       # samples without change while the plan moves -> stuck
  stuck_tolerance: 1.0e-9
  stuck_motion: 1.0e-3    # planned change over the window that makes "no change" suspicious
  tolerance: {q_fb: 0.01} # rad: |q - q(0) - integral(qd)| beyond it -> position/velocity mismatch
  latch: true             # a sensor found faulty stays untrusted for the rest of the cycle
reasoner:
  name: component_based
  link_tolerance: 0.05    # k: a link length outside l(1 +- k) is a translational fault
  sensitivity_min: 0.1    # a joint explains a coordinate if its Jacobian entry is >= this share
  explain_fraction: 0.5   # share of the residual a link must explain to be reported
  root_ratio: 0.1         # dynamic isolation: joints within this share of the worst residual
  joint_gain: 0.1         # kinematic isolation: share of the end-effector deviation each
                          # further joint must explain
isolation: dynamic    # dynamic: the joint behind an orientation fault is the one whose row of
                      # the closed-loop model (controller + rigid dynamics) is violated;
                      # kinematic: the fewest out-of-bounds joints that explain the end-effector
residual_window: 25   # samples averaged in the dynamic residual
residual_margin: 2.0  # threshold = margin x the largest residual of the healthy reference
report_cycle: 0       # the cycle shown as Table 2 and in the figures
plots: true
