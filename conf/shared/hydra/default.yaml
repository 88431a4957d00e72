# Hydra settings of every app (conf/<app>/hydra links here; selected by `- hydra: default`).
# Each app's config.yaml sets only what is its own: hydra.job.name (which names its output
# folders and log file) and hydra.help (its --help text).
job:
  chdir: false         # relative paths are taken from the directory the command was started in
# Each run's folder (.hydra/: its config, overrides, log) goes under the app's data_root, beside
# what the run writes (datasets, mlflow.db), not into an outputs/ folder wherever the command
# was started; training logs the folder's .hydra/ with its MLflow run.
run:
  dir: ${data_root}/hydra/${hydra:job.name}/${now:%Y-%m-%d}/${now:%H-%M-%S}
sweep:
  dir: ${data_root}/hydra/multirun/${hydra:job.name}/${now:%Y-%m-%d}/${now:%H-%M-%S}
  subdir: ${hydra:job.num}
help:
  footer: ""
  template: |
    ${hydra.help.header}
    == Config groups ==
    $APP_CONFIG_GROUPS
    == Config (defaults) ==
    $CONFIG
    ${hydra.help.footer}
