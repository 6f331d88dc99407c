# UCI "Robot Execution Failures", LP5: failures in motion with part (164 instances).
# The same sensor and format as LP1 (uci_lp1.yaml, its channel map); CC BY 4.0.
defaults:
  - uci_lp1
  - _self_

problem: lp5
