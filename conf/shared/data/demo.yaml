# A dataset made by `python -m gearml.generate` (here: its demo default).
dataset: ${data_root}/datasets/demo
split:
  by: condition           # condition: held-out operating cells; unit: whole gearboxes (units designs)
  # test: whole operating conditions [speed_rpm, torque_nm] never seen in training
  test_conditions: [[300.0, 8.0], [100.0, 11.9], [500.0, 5.0]]
  # validation: these replicate seeds of the training conditions (null: the last 25 %)
  val_replicates: null
  test_fraction: 0.25     # by: unit -- fractions of the units (per SNR) for test and val
  val_fraction: 0.25
  seed: 0
  train_units: null        # (by: unit) keep this many training units: learning curves
  calibration_fraction: 0.0  # (by: unit) units per SNR held out for conformal calibration (0: the val units)
