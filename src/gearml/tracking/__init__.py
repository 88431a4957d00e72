"""Tracking: MLflow conventions, model loading and the model registry.

- :mod:`gearml.tracking.conventions`: the default absolute ``sqlite:///`` store
  (``default_tracking_uri``, ``use_tracking_uri``, ``setup_mlflow``), flattened params,
  ``register_model`` under an alias (with a description and test-metric tags), and what
  MLflow 3's UI reads: the experiment kind and gearml's runs view (``experiment_url``,
  ``ui_command``), the dataset input (``log_dataset_input``), run descriptions
  (``describe_run``).
- :mod:`gearml.tracking.artifacts`: the evaluation plots and tables every training run logs
  (``log_evaluation_artifacts``) and the pinned ``pip_requirements`` of a logged model.
- :mod:`gearml.tracking.loading`: ``load_model`` -> ``LoadedModel`` (a logged model with the
  card it was trained with).
- :mod:`gearml.tracking.registry`: ``list_models`` and ``promote`` (``python -m gearml.registry``).
"""
