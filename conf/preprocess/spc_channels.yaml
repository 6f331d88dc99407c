# The 19 SPC channels of paper 001 (q_err, qd_err, tau_err per joint + accelerometer),
# shift/scale learned from the normal reference cycles.
name: spc_channels
joints: null            # null: every joint with a q_cmd_<i> channel; []: none (acc only)
velocity: from_angles   # qd_err = d(q_cmd - q_fb)/dt; `channels`: qd_cmd - qd_fb
acc: true               # include the accelerometer channels (kind acc)
vibration: null         # beyond the paper: {band_hz: [lo, hi], window: n} adds vib_<acc> (band RMS)
