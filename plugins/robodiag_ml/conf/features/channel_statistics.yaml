# Per-channel statistics of whole operations (robodiag_ml/statistics.py): mean, std, min, max,
# rms, ptp, skew, kurtosis, slope, first and last sample of every channel.
name: channel_statistics
channels: [all]
stats: [mean, std, min, max, rms, ptp, skew, kurtosis, slope, first, last]
