# PCA-SPC (paper 001): Xbar-R charts with Nelson rules for detection, fuzzy RHI for health.
name: spc
description: data-driven detection (PCA, Xbar-R, Nelson rules) and health evaluation (fuzzy RHI)
stages:
  acquire: sim.acquire
  baseline: spc.baseline
  detect: spc.detect
  acquire_evaluation: sim.acquire_evaluation
  health_baseline: health.baseline
  health: health.evaluate
