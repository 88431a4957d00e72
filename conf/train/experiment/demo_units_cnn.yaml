# @package _global_
# The units demo's CNN: the whitened TSA residual image (angle x order, dB above the noise
# left in the average; experiment=tsa_cnn) of each monitored recording, on held-out units.
#   python -m gearml.train experiment=demo_units_cnn
defaults:
  - override /data: demo_units
  - override /model: cnn
features:
  tsa_angle: speed
  image:
    kind: tsa_residual
    dynamic_range_db: 40.0
model:
  standardize: false
  global_pool: max
