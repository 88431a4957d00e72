name: hgb
family: boosting
kind: hgb              # sklearn HistGradientBoosting
n_estimators: 300
learning_rate: 0.05
max_depth: null
max_leaf_nodes: 31
# P(faulty) calibrated on the validation split, inside the logged detector: none | sigmoid | isotonic
calibration: sigmoid
# feature columns used: those starting with one of these prefixes, e.g. [rel_] for the
# baseline-relative statistics only; null: every feature column
columns: null
