# python -m gearml.train [overrides]   -- see `python -m gearml.train --help`
defaults:
  - hydra: default
  - data: demo               # a generated dataset (conf/shared/data)
  - features: default
  - model: hgb
  - trainer: default
  - logger: mlflow           # conf/shared/logger
  - executor: none           # feature extraction: none = local, trainer.n_jobs | local | dask (as generate)
  - _self_
  - optional experiment: null

seed: 0
# conformal grade sets and pitted-area intervals (gearml.models.conformal, by crepes), fitted
# after the model on the calibration units: coverage null = none; split auto = the units of
# data.split.calibration_fraction when there are some, else the validation units
conformal:
  coverage: 0.9
  split: auto               # auto | calibration | val
  area_normalized: true     # area interval scaled by the grade-mixture spread (false: one width for all)
  noise_bins: 4             # Mondrian bins over tsa_noise_db (the TSA's SNR estimate, equal calibration
                            # counts): coverage per noise level, not only over the mix; 1: none
data_root: data

hydra:
  job:
    name: train
  help:
    app_name: gearml.train
    header: |
      python -m gearml.train [KEY=VALUE ...] [GROUP=OPTION ...] [--multirun]

      Train pitting detection (healthy vs faulty), severity grading (ordinal grades) and
      pitted-area regression on a generated dataset, with splits by recording: the test
      split holds whole operating conditions (speed x torque) never seen in training, the
      validation split held-out seeds. Reports test metrics only, beside a majority-class
      and an RMS/kurtosis threshold baseline, and logs everything to MLflow (default: the
      sqlite store <data_root>/mlflow.db; MLFLOW_TRACKING_URI overrides). Models are
      registered as gearml-detector / gearml-grader with the alias 'candidate'.

      Examples:
        python -m gearml.train                                  # HistGradientBoosting on the demo
        python -m gearml.train model=cnn
        python -m gearml.train --multirun model=hgb,lightgbm,xgboost,cnn
        python -m gearml.train data=paper_full model=lightgbm
        python -m gearml.train data=paper_full features.tsa_angle=speed   # TSA angle from an encoder-grade speed channel
        python -m gearml.train data=paper_full experiment=tsa_cnn         # CNN on the whitened TSA residual
    footer: |
      Config groups live in conf/train/ (data, features, model, trainer, logger, experiment).
      Promote a model:  python -m gearml.registry promote gearml-detector VERSION
