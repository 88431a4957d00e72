# @package _global_
# The full-size units design (`python -m gearml.generate experiment=fleet`): gradient
# boosting on the scalar features plus the baseline-relative statistics, scored on 120
# held-out gearboxes. Learning curves: `data.split.train_units=N` (N of the 560 training
# units; benchmarks/learning_curve.py runs the sizes and logs the curve to MLflow).
defaults:
  - override /data: fleet
features:
  tsa_angle: speed
  baseline: true
  # the learned matched-subspace statistics (gearml.features.modulation): rel_mod_z_max, the
  # one-sided matched filter rel_mf_z_max and their cold counterparts tsa_mod_z_max and
  # tsa_mf_z_max; held-out AUROC at 10 / 20 dB 0.723 / 0.934 with the first (session 12),
  # 0.776 / 0.944 with all four (session 13; README, "A learned matched-subspace detector")
  modulation: true
model:
  # 2,160 validation recordings: past the ~1,000 below which the sigmoid is the robust choice
  # (gearml.models.calibration), so the centred isotonic map (README, "Calibration")
  calibration: isotonic
