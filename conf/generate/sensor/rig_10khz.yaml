# Accelerometer on the pinion bearing housing, sampled like the seed's rig (10 kHz).
fs_hz: 10000.0
duration_s: 2.0
snr_db: [20.0]                     # grid factor; null for noiseless
housing:
  n_modes: 2
  resonance_range_hz: [2000.0, 6000.0]   # nuisance: drawn per recording
  damping_range: [0.02, 0.05]
  gain_range: [0.5, 1.5]
# Optional: second_stage (an additive tone locked to the input shaft, for a gear stage the
# dynamics do not model; gearml.signals.sensor.ShaftLockedTone), set in
# experiment/rig_sim.yaml. Absent means off; it is not written here as null, because a new
# key would change the config hash of every existing dataset. On the command line:
# +sensor.second_stage='{order:19.2,n_harmonics:3,amplitude_ratio_range:[0.005,0.1],harmonic_weight_range:[0.1,1.0],am_order:0.3,am_depth_range:[0.0,0.3]}'
# Optional: shaft (housing acceleration of shaft unbalance, ISO 21940-11 balance grades, and
# coupling misalignment harmonics through the mount's accelerance;
# gearml.signals.sensor.ShaftExcitation), set in experiment/rig_sim_errors.yaml; absent = off,
# for the same reason.
