# UCI "Robot Execution Failures", LP3: position of part after a transfer failure
# (47 instances; its normal class is "ok").
# The same sensor and format as LP1 (uci_lp1.yaml, its channel map); CC BY 4.0.
defaults:
  - uci_lp1
  - _self_

problem: lp3
normal: [ok]
