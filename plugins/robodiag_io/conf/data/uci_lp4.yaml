# UCI "Robot Execution Failures", LP4: failures in approach to ungrasp position (117 instances).
# The same sensor and format as LP1 (uci_lp1.yaml, its channel map); CC BY 4.0.
defaults:
  - uci_lp1
  - _self_

problem: lp4
