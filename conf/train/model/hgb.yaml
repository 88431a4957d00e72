name: hgb
family: boosting
kind: hgb              # sklearn HistGradientBoosting
n_estimators: 300
learning_rate: 0.05
max_depth: null
max_leaf_nodes: 31
# P(faulty) calibrated on the validation split, inside the logged detector: none | sigmoid |
# isotonic | auto (the map with the lowest out-of-fold Brier score over folds of validation units)
calibration: sigmoid
# feature columns used: those starting with one of these prefixes, e.g. [rel_] for the
# baseline-relative statistics only; null: every feature column
columns: null
# the detector's own columns, the same prefix rule within `columns` (null: the detector uses
# `columns` too), e.g. [rel_mf_, tsa_mf_] for the matched filters alone
detector_columns: null
