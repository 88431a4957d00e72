"""MLflow conventions: an absolute sqlite store by default, flattened params, registry, and
what makes MLflow 3's UI open a gearml experiment on its runs (kind, description, runs view)."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
import subprocess
from pathlib import Path

__all__ = ["LoggerConfig", "default_tracking_uri", "describe_run", "experiment_url", "flatten", "git_commit",
           "headline_metrics", "log_dataset_input", "setup_mlflow", "register_model", "ui_command"]

#: The experiment tag MLflow 3 stores an experiment's kind in; its UI knows
#: ``genai_development`` and ``custom_model_development`` (mlflow/server/js, ExperimentKind).
#: Untagged, MLflow 3.18 treats an experiment as GenAI and opens its "Send your first trace" page.
EXPERIMENT_KIND_TAG = "mlflow.experimentKind"
EXPERIMENT_KIND = "custom_model_development"
#: The tag MLflow shows as an experiment's, run's description (its "note").
NOTE_TAG = "mlflow.note.content"
#: The runs-table view gearml keeps in each experiment: the UI reads a view named ``K`` from the
#: experiment tag ``mlflow.sharedViewState.K`` when the URL says ``viewStateShareKey=K``.
RUNS_VIEW = "gearml"
_VIEW_TAG = "mlflow.sharedViewState." + RUNS_VIEW
#: headline test metrics, in this order, shown as columns of the runs table when logged
HEADLINE_METRICS = ("test_detect_balanced_accuracy", "test_detect_auroc", "test_grade_macro_f1",
                    "test_area_area_mae", "detect_balanced_accuracy", "detect_auroc", "grade_macro_f1")
#: the UI's default port (``mlflow ui``), for the printed address
UI_ADDRESS = "http://127.0.0.1:5000"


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


def ui_command(uri: str, experiment: str | None = None) -> str:
    """The ``mlflow ui`` command for ``uri``; with ``experiment``, and the address of its runs
    (:func:`experiment_url`) to open once the server answers."""
    cmd = f"mlflow ui --backend-store-uri {uri}"
    if experiment is None:
        return cmd
    from mlflow import MlflowClient
    exp = MlflowClient(uri).get_experiment_by_name(experiment)
    return cmd if exp is None else f"{cmd}   # then open {experiment_url(exp.experiment_id)}"


def experiment_url(experiment_id: str, base: str = UI_ADDRESS) -> str:
    """The UI address of an experiment's runs table in gearml's view (headline metric columns).

    ``workflowType=machine_learning``: MLflow 3.18 picks an experiment's landing page from its
    GenAI / Model training switch (stored per browser, GenAI by default), not from the
    experiment's kind tag, so the plain ``#/experiments/<id>`` address lands on the GenAI
    overview; the query selects the runs table whatever the browser remembers.
    """
    return f"{base}/#/experiments/{experiment_id}/runs?workflowType=machine_learning&viewStateShareKey={RUNS_VIEW}"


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
    The experiment is marked as custom model development (``mlflow.experimentKind``) and gets
    gearml's runs view (:func:`experiment_url`), also when it was created before either existed.
    """
    import mlflow
    use_tracking_uri(uri)
    client = mlflow.MlflowClient(uri)
    if client.get_experiment_by_name(experiment) is None and uri.startswith("sqlite:"):
        root = Path(data_root or Path(uri[len("sqlite:///"):]).parent)
        if not root.is_absolute():
            root = Path(cwd or os.getcwd()) / root
        client.create_experiment(experiment, artifact_location=(root.resolve() / "mlartifacts").as_uri())
    exp = mlflow.set_experiment(experiment)
    if exp.tags.get(EXPERIMENT_KIND_TAG) != EXPERIMENT_KIND:
        client.set_experiment_tag(exp.experiment_id, EXPERIMENT_KIND_TAG, EXPERIMENT_KIND)
    if _VIEW_TAG not in exp.tags:
        _set_runs_view(client, exp.experiment_id, ())
    return mlflow


def _set_runs_view(client, experiment_id: str, metrics) -> None:
    """Store gearml's runs view in the experiment: the run name column wide enough for
    gearml's ``model|dataset|split`` names, the description (task, family, dataset, headline
    metrics), dataset and models columns, and ``metrics`` as columns, newest runs first.

    The payload is the UI's shared-view state as plain JSON (MLflow 3.18 reads a plain JSON
    value besides its own compressed form): search facets and the runs-table state under the
    UI's own keys (``selectedColumns``, ``columnOrder``, ``columnWidths``; column ids
    ``attributes.`Dataset```, ``metrics.`name```), as MLflow 3.18's bundle names them.
    """
    attr = {c: f"attributes.`{c}`" for c in ("Run Name", "Description", "Dataset", "Models")}
    shown = [f"metrics.`{m}`" for m in metrics]
    # the UI applies widths only to the columns its columnOrder lists (the run name column is
    # 190 px by default: "hgb|demo_units|unit-split|baseline" would be cut)
    order = [attr["Run Name"], *shown, attr["Dataset"], attr["Description"], attr["Models"]]
    widths = {attr["Run Name"]: 300, attr["Description"]: 420, **{c: 180 for c in shown}}
    state = {"orderByKey": "attributes.start_time", "orderByAsc": False,
             "selectedColumns": [attr["Description"], attr["Dataset"], attr["Models"], *shown],
             "columnOrder": order, "columnWidths": widths}
    client.set_experiment_tag(experiment_id, _VIEW_TAG, json.dumps(state))


def log_dataset_input(manifest, *, name: str, content_hash: str, path, target: str = "grade") -> None:
    """Log a gearml dataset as the active run's MLflow dataset input (context ``training``):
    its name, the first 16 hex digits of its content hash as the digest (MLflow caps digests at
    36 characters; the full hash is the run's ``dataset.hash`` tag), its folder as the source and
    the manifest (one row per recording, every label) for the schema and row count."""
    import warnings

    import mlflow
    from mlflow.data.sources import LocalArtifactDatasetSource
    # the source given as an object: a bare path matches two registered source types and MLflow
    # warns; the schema hint about integer columns concerns model signatures, not a manifest
    source = LocalArtifactDatasetSource(str(Path(path).resolve()))
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Hint: Inferred schema contains integer column")
        ds = mlflow.data.from_pandas(manifest, source=source, targets=target, name=name, digest=content_hash[:16])
        mlflow.log_input(ds, context="training", tags={"dataset.hash": content_hash})   # infers the schema


def headline_metrics(metrics: dict, task: str | None = None) -> dict:
    """The :data:`HEADLINE_METRICS` in ``metrics`` (those of one ``task`` -- ``detect``,
    ``grade``, ``area`` -- when given), in that order."""
    keep = [k for k in HEADLINE_METRICS if k in metrics]
    if task is not None:
        keep = [k for k in keep if k.removeprefix("test_").startswith(f"{task}_")]
    return {k: float(metrics[k]) for k in keep}


def describe_run(task: str, family: str, dataset: str, metrics: dict) -> str:
    """The active run's description (MLflow's note, shown in the runs table and on the run's
    page): ``task; family; dataset; metric value, ...`` over the :data:`HEADLINE_METRICS` the run
    logged. The experiment's runs view (:func:`experiment_url`) gets those metrics as columns.
    Returns the description."""
    import mlflow
    shown = headline_metrics(metrics)
    text = (f"{task}; {family}; dataset {dataset}; "
            + ", ".join(f"{k.removeprefix('test_')} {v:.3f}" for k, v in shown.items()))
    mlflow.set_tag(NOTE_TAG, text)
    run = mlflow.active_run()
    _set_runs_view(mlflow.MlflowClient(), run.info.experiment_id, shown)
    return text


#: the version tag holding the validation score the alias choice compares
SCORE_TAG = "val_score"


def register_model(model_uri: str, name: str, alias: str, *, score: float | None = None,
                   score_name: str = "val_detect_auroc", dataset_hash: str | None = None,
                   tags: dict | None = None, metrics: dict | None = None):
    """Register ``model_uri`` as a new version of ``name``; point ``alias`` at it unless the
    version ``alias`` points at now scored better on the same validation data.

    ``score``: the new model's validation score (larger is better; e.g. the detection AUROC
    per recording on the validation split), written with ``score_name`` and ``dataset_hash``
    as version tags. The alias moves when it points nowhere yet, when its version has no
    score or was validated on another dataset (``dataset.hash`` differs), or when the new
    score is strictly higher; a model without a ``score`` always takes it. Returns
    ``(model_version, moved)``.

    ``metrics`` (the run's test metrics for this model's task, e.g. ``test_detect_auroc``) are
    written as version tags too, and the version's description says what it is: task, family,
    model, dataset and those metrics (the registry UI shows a version's source run only by name).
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
    version_tags.update({k: f"{float(v):.6g}" for k, v in (metrics or {}).items()})
    for k, v in version_tags.items():
        client.set_model_version_tag(name, mv.version, k, str(v))
    client.update_model_version(name, mv.version, description=_version_description(version_tags, metrics or {}))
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


def _version_description(tags: dict, metrics: dict) -> str:
    """``detect model: boosting (hgb), dataset 1a2b..., validation val_detect_auroc 0.912;
    test detect_balanced_accuracy 0.913, detect_auroc 0.939`` -- from what the version's tags hold."""
    head = f"{tags.get('task', 'gearml')} model: {tags.get('family', '?')}"
    if "model" in tags:
        head += f" ({tags['model']})"
    if "dataset.hash" in tags:
        head += f", dataset {str(tags['dataset.hash'])[:16]}"
    if SCORE_TAG in tags:
        head += f", validation {tags.get('val_score_name', SCORE_TAG)} {float(tags[SCORE_TAG]):.3f}"
    if metrics:
        head += "; test " + ", ".join(f"{k.removeprefix('test_')} {float(v):.3f}" for k, v in metrics.items())
    return head
