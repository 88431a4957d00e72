"""MLflow conventions: an absolute sqlite store by default, flattened params, registry."""

from __future__ import annotations

import os
from dataclasses import dataclass
import subprocess
from pathlib import Path

__all__ = ["LoggerConfig", "default_tracking_uri", "flatten", "git_commit", "setup_mlflow", "register_model",
           "ui_command"]


@dataclass(frozen=True)
class LoggerConfig:
    """The ``logger`` config group (``conf/shared/logger/mlflow.yaml``): where runs go."""

    tracking_uri: str | None = None     # None: $MLFLOW_TRACKING_URI, else the data_root sqlite store
    experiment: str = "gearml-pitting"
    register: bool = True               # register gearml-detector / gearml-grader versions
    alias: str = "candidate"            # the alias the new versions receive
    eval_experiment: str = "gearml-evaluation"

    def uri(self, data_root, cwd=None) -> str:
        """The tracking URI: ``tracking_uri``, else :func:`default_tracking_uri`."""
        return self.tracking_uri or default_tracking_uri(data_root, cwd)


def default_tracking_uri(data_root, cwd=None) -> str:
    """``$MLFLOW_TRACKING_URI`` if set, else ``sqlite:///<abs data_root>/mlflow.db``.

    Absolute, so Hydra's per-run folders never scatter databases.
    """
    env = os.environ.get("MLFLOW_TRACKING_URI")
    if env:
        return env
    root = Path(data_root)
    if not root.is_absolute():
        root = Path(cwd or os.getcwd()) / root
    root.mkdir(parents=True, exist_ok=True)
    return f"sqlite:///{root.resolve() / 'mlflow.db'}"


def ui_command(uri: str) -> str:
    return f"mlflow ui --backend-store-uri {uri}"


def flatten(cfg: dict, prefix: str = "") -> dict[str, str]:
    """{"model": {"lr": 1}} -> {"model.lr": "1"} (values as strings, MLflow-sized)."""
    out: dict[str, str] = {}
    for k, v in cfg.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, key + "."))
        else:
            out[key] = str(v)[:6000]
    return out


def git_commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                              cwd=Path(__file__).resolve().parent, timeout=5).stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def use_tracking_uri(uri: str) -> None:
    """``mlflow.set_tracking_uri(uri)`` without leaving ``$MLFLOW_TRACKING_URI`` behind.

    MLflow 3's set_tracking_uri also exports the variable, which
    :func:`default_tracking_uri` reads first: a second run in the same process with
    another data_root would then log into the first run's store. Keep the caller's
    environment (a user's own ``$MLFLOW_TRACKING_URI`` stays as it was).
    """
    import mlflow
    before = os.environ.get("MLFLOW_TRACKING_URI")
    mlflow.set_tracking_uri(uri)
    if before is None:
        os.environ.pop("MLFLOW_TRACKING_URI", None)
    else:
        os.environ["MLFLOW_TRACKING_URI"] = before


def setup_mlflow(uri: str, experiment: str, data_root=None, cwd=None):
    """Point MLflow at ``uri`` and select ``experiment``, creating it if needed.

    For a sqlite store the experiment's artifacts go to ``<data_root>/mlartifacts``
    (absolute), not to MLflow's default ``./mlruns`` of whatever the working directory is.
    """
    import mlflow
    use_tracking_uri(uri)
    client = mlflow.MlflowClient(uri)
    if client.get_experiment_by_name(experiment) is None and uri.startswith("sqlite:"):
        root = Path(data_root or Path(uri[len("sqlite:///"):]).parent)
        if not root.is_absolute():
            root = Path(cwd or os.getcwd()) / root
        client.create_experiment(experiment, artifact_location=(root.resolve() / "mlartifacts").as_uri())
    mlflow.set_experiment(experiment)
    return mlflow


#: the version tag holding the validation score the alias choice compares
SCORE_TAG = "val_score"


def register_model(model_uri: str, name: str, alias: str, *, score: float | None = None,
                   score_name: str = "val_detect_auroc", dataset_hash: str | None = None,
                   tags: dict | None = None):
    """Register ``model_uri`` as a new version of ``name``; point ``alias`` at it unless the
    version ``alias`` points at now scored better on the same validation data.

    ``score``: the new model's validation score (larger is better; e.g. the detection AUROC
    per recording on the validation split), written with ``score_name`` and ``dataset_hash``
    as version tags. The alias moves when it points nowhere yet, when its version has no
    score or was validated on another dataset (``dataset.hash`` differs), or when the new
    score is strictly higher; a model without a ``score`` always takes it. Returns
    ``(model_version, moved)``.
    """
    import math

    import mlflow
    from mlflow import MlflowClient
    from mlflow.exceptions import MlflowException
    mv = mlflow.register_model(model_uri, name)
    client = MlflowClient()
    version_tags = dict(tags or {})
    if score is not None:
        version_tags.update({SCORE_TAG: repr(float(score)), "val_score_name": score_name})
    if dataset_hash is not None:
        version_tags["dataset.hash"] = dataset_hash
    for k, v in version_tags.items():
        client.set_model_version_tag(name, mv.version, k, str(v))
    moved = True
    if score is not None:
        try:
            current = client.get_model_version_by_alias(name, alias)
        except MlflowException:
            current = None
        if current is not None and current.version != mv.version:
            old = current.tags.get(SCORE_TAG)
            same_data = dataset_hash is not None and current.tags.get("dataset.hash") == dataset_hash
            same_score = current.tags.get("val_score_name") == score_name
            if old is not None and same_data and same_score:
                old_score = float(old)
                new_score = float(score) if math.isfinite(float(score)) else -math.inf
                moved = new_score > old_score
    if moved:
        client.set_registered_model_alias(name, alias, mv.version)
    return mv, moved
