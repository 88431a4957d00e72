# The units demo (`python -m gearml.generate experiment=demo_units`): gearboxes over their
# life, split by whole units.
dataset: ${data_root}/datasets/demo_units
split:
  by: unit                # whole gearboxes per split, stratified by their SNR
  test_conditions: []     # (by: condition only)
  val_replicates: null
  test_fraction: 0.25     # of the units, per SNR
  val_fraction: 0.25
  seed: 0
  train_units: null        # (by: unit) keep this many training units: learning curves
  calibration_fraction: 0.0  # (by: unit) units per SNR held out for conformal calibration (0: the val units)
