"""Load a logged gearml model with the model card it was trained with, and run it.

Family-independent: the card (:class:`gearml.models.card.ModelCard`) says how the inputs
were built, and the logged signature what the model takes -- named feature columns
(``input_kind`` "features") or an image tensor ("images").
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gearml.models.card import CARD_FILE, ModelCard, ModelCardError
from gearml.models.conformal import CONFORMAL_FILE, ConformalPredictor
from gearml.tracking.conventions import use_tracking_uri

__all__ = ["LoadedModel", "load_model"]


@dataclass
class LoadedModel:
    uri: str
    pyfunc: object
    card: ModelCard            # extra_files/feature_config.json: family, task, features, grades, ...
    version: str | None
    run_id: str | None
    # the grader's conformal grade sets and area intervals (extra_files/conformal.json); None: none
    conformal: ConformalPredictor | None = None

    @property
    def task(self) -> str:
        return self.card.task

    @property
    def family(self) -> str:
        return self.card.family

    @property
    def input_kind(self) -> str:
        """``"images"`` for a model whose signature is a tensor, else ``"features"``."""
        schema = self.pyfunc.metadata.get_input_schema()
        return "images" if schema is not None and schema.is_tensor_spec() else "features"

    def input_columns(self) -> list[str]:
        return [c.name for c in self.pyfunc.metadata.get_input_schema().inputs]

    def predict_proba(self, inputs) -> np.ndarray:
        """Class probabilities: (n, 2) for a detector, (n, n_grades) for a grader."""
        if self.input_kind == "features":
            cols = self.input_columns()
            missing = [c for c in cols if c not in inputs.columns]
            if missing:
                raise ValueError(f"feature table lacks the model's inputs {missing[:5]}")
            out = self.pyfunc.predict(inputs[cols])
        else:
            out = self.pyfunc.predict(np.ascontiguousarray(inputs, dtype=np.float32))
        return np.asarray(out, dtype=float)


def load_model(model_uri: str, tracking_uri: str | None = None) -> LoadedModel:
    """``models:/name@alias``, ``models:/name/version``, ``runs:/id/detector`` or a folder."""
    import mlflow
    if tracking_uri:
        use_tracking_uri(tracking_uri)
    try:
        local = Path(mlflow.artifacts.download_artifacts(artifact_uri=model_uri)) \
            if not Path(model_uri).is_dir() else Path(model_uri)
    except Exception as exc:  # MLflow raises several types for unknown names/aliases
        raise ValueError(f"model_uri = {model_uri!r}: cannot be resolved ({exc})") from None
    card_path = local / "extra_files" / CARD_FILE
    if not card_path.is_file():
        raise ValueError(f"model_uri = {model_uri!r}: not a gearml model (no "
                         f"extra_files/{CARD_FILE})")
    try:
        card = ModelCard.read(card_path)
    except ModelCardError as exc:        # names the card's file, field and value
        raise ModelCardError(f"model_uri = {model_uri!r}: {exc}") from None
    conformal = None
    if (local / "extra_files" / CONFORMAL_FILE).is_file():
        try:
            conformal = ConformalPredictor.read(local / "extra_files" / CONFORMAL_FILE)
        except ValueError as exc:
            raise ModelCardError(f"model_uri = {model_uri!r}: {exc}") from None
    pyfunc = mlflow.pyfunc.load_model(str(local))
    version = run_id = None
    if model_uri.startswith("models:/"):
        from mlflow import MlflowClient
        spec = model_uri[len("models:/"):]
        client = MlflowClient()
        if "@" in spec:
            name, alias = spec.split("@", 1)
            mv = client.get_model_version_by_alias(name, alias)
        else:
            name, ver = spec.rsplit("/", 1)
            mv = client.get_model_version(name, ver)
        version, run_id = str(mv.version), mv.run_id
    elif model_uri.startswith("runs:/"):
        run_id = model_uri[len("runs:/"):].split("/", 1)[0]
    return LoadedModel(model_uri, pyfunc, card, version, run_id, conformal)
