# python -m gearml.evaluate model_uri=... [data=...] [split=test|all]
defaults:
  - data: demo
  - logger: mlflow
  - _self_

model_uri: models:/gearml-detector@champion   # or models:/NAME/VERSION, runs:/ID/detector, a folder
split: test            # test: the data config's held-out conditions; all: every recording
data_root: data
trainer:
  n_jobs: -1
  progress: true

hydra:
  job:
    chdir: false
  run:
    dir: outputs/evaluate/${now:%Y-%m-%d}/${now:%H-%M-%S}
  help:
    app_name: gearml.evaluate
    header: |
      python -m gearml.evaluate model_uri=URI [data=GROUP | data.dataset=PATH] [split=test|all]

      Evaluate a logged gearml model (detector or grader) on a generated dataset, on your
      own labelled recordings (data=recordings data.manifest=PATH), or on a public dataset
      in its published layout (data=phm2023 | mcc5_thu | seu_gearset data.root=FOLDER;
      data.grade_map maps its severity levels to the model's grades). Its inputs are
      rebuilt from the feature config logged with it. Metrics per recording are printed and
      logged as a run in the experiment logger.eval_experiment (default
      gearml-evaluation). Exit code 2 for an unknown model or dataset.
    footer: ""
    template: |
      ${hydra.help.header}
      == Config groups ==
      $APP_CONFIG_GROUPS
      == Config (defaults) ==
      $CONFIG
