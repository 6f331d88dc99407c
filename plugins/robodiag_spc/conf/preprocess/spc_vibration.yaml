# Paper 001's 19 channels plus one vibration channel per accelerometer (beyond the paper):
# vib_acc_z = rolling RMS of acc_z band-passed to band_hz (Butterworth, zero phase). The band
# covers the twin's joint-5 belt mode, ~71 Hz healthy, ~41 Hz with a loose belt; 6 ms sampling
# puts the Nyquist frequency at 83.3 Hz. See docs/results.md, belt looseness.
defaults:
  - spc_channels
  - _self_
vibration:
  band_hz: [20, 50]  # pass band, Hz, inside (0, Nyquist)
  window: 25         # samples of the centred RMS window (25 x 6 ms = 150 ms)
  order: 4           # Butterworth order (band-pass of order 2*order)
