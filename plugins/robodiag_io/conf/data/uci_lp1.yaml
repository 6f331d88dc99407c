# UCI "Robot Execution Failures", LP1: failures in approach to grasp position (88 instances).
# Seabra Lopes & Camarinha-Matos, Universidade Nova de Lisboa, 1999; CC BY 4.0. The files are
# shipped in robodiag_io/data/uci (ATTRIBUTION.md there). Each instance: a class line, then 15
# rows of the wrist force/torque sensor (Fx Fy Fz Tx Ty Tz, integers, units not given by the
# data set: kept as raw counts) over 315 ms, i.e. 21 ms apart (the uci source's sample_time);
# normal instances are class "normal" (the default of data.normal). lp2..lp5 extend this map.
name: uci
problem: lp1
channels:
  - {column: Fx, name: Fx, kind: force, axis: Fx, unit: raw}
  - {column: Fy, name: Fy, kind: force, axis: Fy, unit: raw}
  - {column: Fz, name: Fz, kind: force, axis: Fz, unit: raw}
  - {column: Tx, name: Tx, kind: force, axis: Tx, unit: raw}
  - {column: Ty, name: Ty, kind: force, axis: Ty, unit: raw}
  - {column: Tz, name: Tz, kind: force, axis: Tz, unit: raw}
recordings: others      # io.acquire: the runs detect judges (others | all | [classes])
