# python -m gearml.rig [overrides]: real-rig validation (see `--help`)
defaults:
  - logger: mlflow
  - _self_

seed: 0
data_root: data
data:
  real_folder: ../shared/data/spectraquest-gfd   # read in place, never copied
  channel: a1
  spr_range: [400.0, 470.0]     # samples per input-shaft revolution searched for the 32x mesh line
  sim_dataset: ${data_root}/datasets/rig_sim   # python -m gearml.generate experiment=rig_sim
features:
  revs_per_window: 16
  max_order: 120
experiments: [real_to_real, sim_to_real, sim_to_real_adapted, few_shot_k1, few_shot_k3]
models: [hgb, logreg]
logger:
  experiment: rig-validation

hydra:
  job:
    chdir: false
  run:
    dir: outputs/rig/${now:%Y-%m-%d}/${now:%H-%M-%S}
  help:
    app_name: gearml.rig
    header: |
      python -m gearml.rig [experiments=[real_to_real,sim_to_real]] [models=[hgb,logreg]] [KEY=VALUE ...]

      Validation on the SpectraQuest recordings in data.real_folder (healthy vs broken
      tooth, 7 loads): real_to_real = leave-one-load-out; sim_to_real = trained on the
      rig-matched simulated dataset data.sim_dataset only (make it first with
      `python -m gearml.generate experiment=rig_sim`). Order-domain windows (speed from the
      32x mesh line: the sampling rate is undocumented), splits by file, per-window and
      per-recording metrics beside baselines, logged to MLflow experiment rig-validation.
    footer: ""
    template: |
      ${hydra.help.header}
      == Config (defaults) ==
      $CONFIG
