"""Inference: scoring recordings with a logged model.

- :mod:`gearml.inference.recordings`: what predict and evaluate share: one recording scored
  by a loaded model (``predict_file``), the per-file error (``FileError``), channel specs and
  manifest tables (``channel_specs``, ``read_table``).
- :mod:`gearml.inference.predict`: batch prediction on files and folders, resumable, one
  output row per file (``predict``, ``predict_file``, ``predict_chunk``); the job of
  ``python -m gearml.predict``.
- :mod:`gearml.inference.conformal`: the conformal grade-set and pitted-area interval columns
  of a prediction row (``conformal_columns``).
- :mod:`gearml.inference.evaluate`: a logged model scored on a labelled dataset, generated or
  in a public layout, as an MLflow run (``evaluate``); the job of ``python -m gearml.evaluate``.
"""
