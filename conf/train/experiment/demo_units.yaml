# @package _global_
# The units demo (`python -m gearml.generate experiment=demo_units`): gradient boosting on
# the scalar features plus each recording's statistics against its own unit's healthy
# baseline, scored on held-out gearboxes (python -m gearml.train experiment=demo_units).
defaults:
  - override /data: demo_units
features:
  tsa_angle: speed      # the simulator's speed channel is encoder-grade: 64 marks a revolution
  baseline: true
