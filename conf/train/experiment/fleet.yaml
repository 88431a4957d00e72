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
  # the learned matched-subspace statistic (gearml.features.modulation): +0.03 AUROC at 10
  # and 20 dB on the fleet's held-out units (README, "A learned matched-subspace detector")
  modulation: true
model:
  # 2,160 validation recordings: past the ~1,000 below which the sigmoid is the robust choice
  # (gearml.models.calibration), so the centred isotonic map (README, "Calibration")
  calibration: isotonic
