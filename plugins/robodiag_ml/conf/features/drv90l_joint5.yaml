# Paper 001 §3.2.2 / §4.3 on the joint-5 diagnostic operation: mean and variance of the joint
# angle error (q_cmd_5 - q_fb_5, Eq. 1) and of the joint torque (Eqs. 10-11), and the FFT
# amplitudes at 38 and 68 Hz of the torque, the angle error and the accelerometer.
# auto_lines adds per channel the line (within auto_band_hz, the structural vibration band above
# the sweep's low motion harmonics) that best separates the classes in the training operations
# (ANOVA F; fitted inside each training fold). On the twin the 38/68 Hz lines alone give 0.91
# holdout accuracy (plugins/robodiag_ml/README.md). sample_time: the operations' sampling, so
# that a line above the Nyquist frequency is refused before anything runs.
defaults:
  - signal_features  # the component with its own defaults
  - _self_
stats_channels: [q_err_5, tau_fb_5]
stats: [mean, var]
fft_channels: [tau_fb_5, q_err_5, acc_z]
fft_hz: [38.0, 68.0]
auto_lines: 1
auto_band_hz: [20.0, 80.0]
sample_time: ${acquire.evaluation.task.sample_time}
