# Accelerometer on the pinion bearing housing, sampled like the seed's rig (10 kHz).
fs_hz: 10000.0
duration_s: 2.0
snr_db: [20.0]                     # grid factor; null for noiseless
housing:
  n_modes: 2
  resonance_range_hz: [2000.0, 6000.0]   # nuisance: drawn per recording
  damping_range: [0.02, 0.05]
  gain_range: [0.5, 1.5]
