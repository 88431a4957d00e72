"""python -m gearml.train on a tiny generated dataset, tracked in a temporary MLflow store."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from gearml.datasets.store import open_dataset
from gearml.tracking.conventions import use_tracking_uri

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def root(ci_root_copy):
    """The session's ci dataset (feature cache included) in a data_root of this module's
    own: these tests train and register into <root>/mlflow.db."""
    return ci_root_copy("train")


def _train_cfg(compose, root, *overrides):
    cfg = compose("train", ["experiment=train_ci", f"data_root={root}",
                            f"logger.tracking_uri=sqlite:///{root}/mlflow.db", *overrides])
    cfg["_cwd"] = str(root)
    return cfg


# hgb end to end in the fast set; the other kinds too in `make test` (tests/models/test_boosting.py
# builds and fits every kind quickly)
@pytest.mark.parametrize("model", ["hgb", pytest.param("lightgbm", marks=pytest.mark.slow),
                                   pytest.param("xgboost", marks=pytest.mark.slow)])
def test_boosting_run_is_tracked_registered_and_loadable(compose, root, model):
    import mlflow
    from gearml.training.run import train
    res = train(_train_cfg(compose, root, f"model={model}"))
    m = res["metrics"]
    for key in ("test_detect_balanced_accuracy", "test_detect_auroc", "test_grade_macro_f1",
                "test_grade_grade_mae", "test_area_area_mae", "test_window_detect_accuracy",
                "baseline_majority_detect_balanced_accuracy", "baseline_threshold_detect_auroc"):
        assert key in m and np.isfinite(m[key]) or key.endswith("auroc")
    assert m["baseline_majority_detect_balanced_accuracy"] == pytest.approx(0.5)
    client = mlflow.MlflowClient(res["tracking_uri"])
    run = client.get_run(res["run_id"])
    assert run.info.run_name == f"{model}|ci|condition-split"
    assert run.info.artifact_uri.startswith((root / "mlartifacts").as_uri())
    assert run.data.tags["dataset.hash"] == open_dataset(root / "datasets/ci").card["content_hash"]
    assert run.data.params["model.name"] == model and run.data.params["n_test_recordings"] == "8"
    arts = {a.path for a in client.list_artifacts(res["run_id"], "plots")}
    assert {"plots/confusion_detect.png", "plots/confusion_grade.png", "plots/roc_detect.png",
            "plots/accuracy_per_condition_detect.png", "plots/feature_importance.png"} <= arts
    # test predictions only come from the held-out condition (500 rpm)
    local = mlflow.artifacts.download_artifacts(run_id=res["run_id"], artifact_path="tables",
                                                tracking_uri=res["tracking_uri"])
    preds = pd.read_parquet(Path(local) / "test_predictions.parquet")
    assert set(preds.speed_rpm) == {500.0} and preds.recording_id.is_unique
    # registered, tagged with its validation score, and loadable with its signature; the
    # candidate alias is on it unless an earlier version scored better on validation
    use_tracking_uri(res["tracking_uri"])
    version = res["registered"]["gearml-detector"]
    mv = client.get_model_version("gearml-detector", str(version))
    assert mv.run_id == res["run_id"] and mv.tags["family"] == "boosting"
    assert float(mv.tags["val_score"]) == pytest.approx(res["val_metrics"]["val_detect_auroc"])
    cand = client.get_model_version_by_alias("gearml-detector", "candidate")
    assert (cand.version == mv.version) == res["alias_moved"]["gearml-detector"]
    if cand.version != mv.version:
        assert float(cand.tags["val_score"]) >= float(mv.tags["val_score"])
    det = mlflow.pyfunc.load_model(f"models:/gearml-detector/{version}")
    from gearml.datasets.feature_cache import feature_table
    table = feature_table(open_dataset(root / "datasets/ci"), {"window_s": 0.5}, n_jobs=1, progress=False)
    cols = [c.name for c in det.metadata.get_input_schema().inputs]
    proba = np.asarray(det.predict(table[cols].head(4)))
    assert proba.shape == (4, 2) and np.allclose(proba.sum(1), 1)


def test_cnn_run_logs_epochs_and_a_pt2_model(compose, root):
    import mlflow
    from gearml.training.run import train
    res = train(_train_cfg(compose, root, "model=cnn", "model.epochs=3", "model.patience=2",
                           "features.image.n_freq=32", "features.image.n_time=32"))
    client = mlflow.MlflowClient(res["tracking_uri"])
    hist = client.get_metric_history(res["run_id"], "val_loss")
    assert 2 <= len(hist) <= 3
    arts = {a.path for a in client.list_artifacts(res["run_id"], "plots")}
    assert {"plots/learning_curves.png", "plots/example_spectrograms.png"} <= arts
    use_tracking_uri(res["tracking_uri"])
    grader = mlflow.pyfunc.load_model(f"runs:/{res['run_id']}/grader")
    x = np.zeros((2, 1, 32, 32), np.float32) + np.random.default_rng(0).standard_normal((2, 1, 32, 32)).astype(np.float32)
    out = np.asarray(grader.predict(x))
    assert out.shape == (2, 2) and np.allclose(out.sum(1), 1, atol=1e-5)


@pytest.mark.slow   # two more trainings (4 s)
def test_training_is_reproducible_from_its_config(compose, root):
    from gearml.training.run import train
    a = train(_train_cfg(compose, root, "model=hgb", "logger.register=false"))
    b = train(_train_cfg(compose, root, "model=hgb", "logger.register=false"))
    assert a["metrics"] == b["metrics"]


def test_bad_split_is_a_config_error(compose, root):
    from gearml.training.run import TrainConfigError, train
    with pytest.raises(TrainConfigError, match="test_conditions"):
        train(_train_cfg(compose, root, "data.split.test_conditions=[[999.0,8.0]]"))


@pytest.mark.slow   # a command run (4 s); tests/test_commands.py checks every command's guard fast
def test_cli_help_tells_the_truth():
    r = subprocess.run([sys.executable, "-m", "gearml.train", "--help"], capture_output=True,
                       text=True, cwd=REPO, timeout=120)
    assert r.returncode == 0
    assert "model: cnn, hgb, lightgbm, xgboost" in r.stdout
    assert "mlflow.db" in r.stdout


def test_evaluate_reproduces_training_test_metrics_and_logs_a_run(compose, root):
    import mlflow
    from gearml import registry
    from gearml.inference.evaluate import EvaluateConfigError, evaluate
    from gearml.training.run import train
    res = train(_train_cfg(compose, root, "model=hgb"))
    version = res["registered"]["gearml-detector"]
    import os
    os.environ["MLFLOW_TRACKING_URI"] = res["tracking_uri"]
    try:
        assert registry.main(["promote", "gearml-detector", str(version)]) == 0
        assert registry.main(["promote", "gearml-detector", "999"]) == 2
    finally:
        del os.environ["MLFLOW_TRACKING_URI"]
    cfg = compose("evaluate", [f"data_root={root}", "data.dataset=" + str(root / "datasets/ci"),
                               "data.split.test_conditions=[[500.0,8.0]]",
                               f"logger.tracking_uri={res['tracking_uri']}",
                               "model_uri=models:/gearml-detector@champion", "trainer.progress=false"])
    cfg["_cwd"] = str(root)
    ev = evaluate(cfg)
    for k in ("balanced_accuracy", "auroc", "accuracy"):
        assert ev["metrics"][k] == pytest.approx(res["metrics"][f"test_detect_{k}"], nan_ok=True)
    run = mlflow.MlflowClient(res["tracking_uri"]).get_run(ev["run_id"])
    assert run.data.tags["model.version"] == str(version)
    assert "detect_balanced_accuracy" in run.data.metrics
    cfg["model_uri"] = "models:/no-such-model@champion"
    with pytest.raises(EvaluateConfigError, match="no-such-model"):
        evaluate(cfg)


@pytest.mark.slow
def test_multirun_sweeps_models_into_one_store(root, tmp_path):
    import mlflow
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    r = subprocess.run([sys.executable, "-m", "gearml.train", "--multirun", "model=hgb,lightgbm",
                        "experiment=train_ci", f"data_root={root}", f"logger.tracking_uri={uri}",
                        "logger.register=false", f"hydra.sweep.dir={tmp_path / 'multirun'}"],
                       capture_output=True, text=True, cwd=REPO, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    client = mlflow.MlflowClient(uri)
    exp = client.get_experiment_by_name("gearml-pitting")
    runs = client.search_runs([exp.experiment_id])
    assert sorted(x.info.run_name for x in runs) == ["hgb|ci|condition-split", "lightgbm|ci|condition-split"]
    for x in runs:  # each sweep job logs its own .hydra folder and overrides
        assert any(a.path == ".hydra" for a in client.list_artifacts(x.info.run_id))
        assert "model=" in x.data.tags["hydra.overrides"]


def test_tsa_cnn_experiment_composes(compose):
    cfg = compose("train", ["experiment=tsa_cnn", "data=paper_full"])
    assert cfg["model"]["family"] == "cnn" and cfg["model"]["standardize"] is False
    assert cfg["model"]["global_pool"] == "max"
    assert cfg["features"]["image"]["kind"] == "tsa_residual" and cfg["features"]["tsa_angle"] == "speed"
    assert cfg["features"]["image"]["n_freq"] == 64          # the rest of the group is kept


@pytest.mark.slow
def test_units_run_scores_held_out_units_with_baseline_relative_inputs(compose, ci_units_root, tmp_path):
    """design=units + features.baseline: split by unit, baseline recordings never scored,
    the baseline-relative columns used, the card and tags say it serves that task."""
    import mlflow
    import shutil
    from gearml.models.card import ModelCard
    from gearml.training.run import train
    root = tmp_path / "root"
    shutil.copytree(ci_units_root, root)
    cfg = compose("train", ["data=demo_units", "data.dataset=${data_root}/datasets/ci_units", f"data_root={root}",
                            f"logger.tracking_uri=sqlite:///{root}/mlflow.db", "features.baseline=true",
                            "features.tsa_angle=speed", "model.n_estimators=20", "trainer.progress=false"])
    cfg["_cwd"] = str(root)
    res = train(cfg)
    client = mlflow.MlflowClient(res["tracking_uri"])
    run = client.get_run(res["run_id"])
    assert run.info.run_name == "hgb|ci_units|unit-split|baseline"
    assert run.data.tags["monitoring"] == "baseline" and run.data.tags["split.by"] == "unit"
    local = mlflow.artifacts.download_artifacts(run_id=res["run_id"], artifact_path="tables",
                                                tracking_uri=res["tracking_uri"])
    preds = pd.read_parquet(Path(local) / "test_predictions.parquet")
    man = open_dataset(root / "datasets/ci_units").manifest.set_index("recording_id")
    assert not man.loc[preds.recording_id, "baseline"].any()                 # never scored
    assert man.loc[preds.recording_id, "unit_id"].nunique() == 1             # one held-out unit
    det = mlflow.pyfunc.load_model(f"models:/gearml-detector/{res['registered']['gearml-detector']}")
    cols = [c.name for c in det.metadata.get_input_schema().inputs]
    assert any(c.startswith("rel_") for c in cols) and "rel_sector_argmax" not in cols
    card = ModelCard.read(Path(mlflow.artifacts.download_artifacts(
        f"models:/gearml-detector/{res['registered']['gearml-detector']}")) / "extra_files" / "feature_config.json")
    assert card.monitoring == "baseline" and card.features["baseline"] is True
