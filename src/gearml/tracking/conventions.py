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


def register_model(model_uri: str, name: str, alias: str):
    """Register ``model_uri`` as a new version of ``name`` and point ``alias`` at it."""
    import mlflow
    from mlflow import MlflowClient
    mv = mlflow.register_model(model_uri, name)
    MlflowClient().set_registered_model_alias(name, alias, mv.version)
    return mv
