# The full-size units design (`python -m gearml.generate experiment=fleet`): 800 gearboxes,
# split by whole units, 0.15 test / 0.15 val / 0.70 train (560 units, 10,080 monitored
# training recordings); `data.split.train_units=N` keeps N of them (learning curves).
dataset: ${data_root}/datasets/fleet
split:
  by: unit
  test_conditions: []
  val_replicates: null
  test_fraction: 0.15
  val_fraction: 0.15
  seed: 0
  train_units: null
  calibration_fraction: 0.0  # (by: unit) units per SNR held out for conformal calibration (0: the val units)
