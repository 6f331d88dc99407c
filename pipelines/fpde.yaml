# FPDE (paper 000): bounds generator, interval filter, component-based reasoning, fault report.
name: fpde
description: model-based fault detection and isolation (First Priority Diagnostic Engine)
stages:
  acquire: sim.acquire
  baseline: fpde.bounds
  detect: fpde.detect
  report: fpde.report
  scenarios: sim.scenarios
  evaluate: fpde.evaluate
  feed: live.feed
  publish: live.publish
  monitor: fpde.monitor
  # a unit over time and the fleet worst first, from the store (robot.unit)
  history: fleet.history
  fleet: fleet.view
