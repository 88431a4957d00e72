# python -m gearml.detectability [data=GROUP | data.dataset=PATH] [split=test|val|train|all]
defaults:
  - hydra: default
  - data: demo               # a generated dataset (conf/shared/data)
  - _self_

split: test            # which split's faulty recordings to bound (as gearml.train splits them)
max_recordings: null   # a seeded random subset (null: all of them)
seed: 0
progress: true
output: null           # optional .parquet/.csv with the per-recording deflections
run_to_run: true       # units designs: also the bound with the run-to-run nuisance (TSA oracle)
tsa_angle: speed       # its TSA angle reference, as the features' tsa_angle
grading_ceiling: true  # units designs: also grading from each pitted state's exact stiffness change
data_root: data

hydra:
  job:
    name: detectability
  help:
    app_name: gearml.detectability
    header: |
      python -m gearml.detectability [data=GROUP | data.dataset=PATH] [split=test] [max_recordings=N]

      Upper bound on detection for a generated dataset: every faulty recording of the
      split is re-simulated without noise beside its healthy twin (same operating point,
      nuisance and seed, no fault); against the dataset's white noise the matched filter on
      their difference is the optimal known-signal detector. Prints the bound on balanced
      accuracy per SNR x grade and pooled (one shared threshold). No model can beat it on
      that data. On a units design also the baseline-relative bound, the grading bound
      between neighbouring states, the run-to-run bound (run_to_run=true) and grading from
      each pitted state's exact stiffness change (grading_ceiling=true: a pit reaches the
      vibration only through it). Exit code 2 for an unknown dataset.
