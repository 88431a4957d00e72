"""python -m gearml.train: model.calibration (fitted on the validation recordings only,
logged inside the detector, ECE before and after) and trainer.device (auto | cpu | cuda)."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch

from gearml.datasets.store import open_dataset
from gearml.models.boosting import BoostingFamily
from gearml.models.cnn import CNNFamily, resolve_device
from gearml.training.run import TrainConfig, TrainConfigError

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def root(ci_root_copy):
    return ci_root_copy("train_calibration")


def _cfg(compose, root, *overrides):
    cfg = compose("train", ["experiment=train_ci", f"data_root={root}",
                            f"logger.tracking_uri=sqlite:///{root}/mlflow.db", "logger.register=false",
                            *overrides])
    cfg["_cwd"] = str(root)
    return cfg


def test_calibration_is_on_by_default_and_typed(compose):
    for model in ("hgb", "lightgbm", "xgboost", "cnn"):
        assert TrainConfig.from_dict(compose("train", [f"model={model}"])).calibration == "sigmoid"
    for exp in ("demo_units", "demo_units_cnn"):
        assert TrainConfig.from_dict(compose("train", [f"experiment={exp}"])).calibration == "sigmoid"
    with pytest.raises(TrainConfigError, match=r"^model\.calibration = 'platt': must be none, sigmoid, isotonic or auto"):
        TrainConfig.from_dict(compose("train", ["model.calibration=platt"]))


def test_the_calibrator_sees_the_validation_recordings_only(compose, root, monkeypatch):
    """Whatever the family fits its calibration on is the validation split: none of the
    test recordings (nor training ones) reach ``calibrate``; the logged detector returns
    the calibrated probability the run scored, and the card names the method."""
    import mlflow
    from gearml.models.card import ModelCard
    from gearml.training.run import train
    seen = []
    real = BoostingFamily.calibrate

    def spy(self, val, method):
        seen.append((set(val.rows.recording_id), set(val.rows.split), method))
        return real(self, val, method)

    monkeypatch.setattr(BoostingFamily, "calibrate", spy)
    res = train(_cfg(compose, root, "model=hgb"))
    (ids, splits, method), = seen
    assert splits == {"val"} and method == "sigmoid"
    local = Path(mlflow.artifacts.download_artifacts(run_id=res["run_id"], artifact_path="tables",
                                                     tracking_uri=res["tracking_uri"]))
    preds = pd.read_parquet(local / "test_predictions.parquet")
    assert ids and not ids & set(preds.recording_id)
    m = res["metrics"]
    for k in ("test_detect_ece", "test_detect_ece_raw", "test_window_detect_ece_raw", "test_detect_auroc_raw"):
        assert np.isfinite(m[k]), k
    run = mlflow.MlflowClient(res["tracking_uri"]).get_run(res["run_id"])
    assert run.data.tags["calibration"] == "sigmoid" and run.data.params["model.calibration"] == "sigmoid"
    # the logged detector: the calibrated P(faulty) the test metrics were computed from
    model_dir = Path(mlflow.artifacts.download_artifacts(f"runs:/{res['run_id']}/detector",
                                                         tracking_uri=res["tracking_uri"]))
    card = ModelCard.read(model_dir / "extra_files" / "feature_config.json")
    assert card.calibration == "sigmoid"
    from gearml.datasets.feature_cache import feature_table
    table = feature_table(open_dataset(root / "datasets/ci"), {"window_s": 0.5}, n_jobs=1, progress=False)
    det = mlflow.pyfunc.load_model(str(model_dir))
    cols = [c.name for c in det.metadata.get_input_schema().inputs]
    rows = table.set_index("recording_id").loc[preds.recording_id].reset_index()
    p = np.asarray(det.predict(rows[cols]))[:, 1]
    p_rec = pd.Series(p).groupby(rows.recording_id.to_numpy()).mean().loc[preds.recording_id]
    np.testing.assert_allclose(p_rec.to_numpy(), preds.p_faulty.to_numpy(), rtol=1e-9)
    # scikit-learn's calibration around the frozen detector (that it changes the
    # probabilities is tests/models/test_calibration.py's: this tiny model is constant)
    from sklearn.calibration import CalibratedClassifierCV
    from sklearn.ensemble import HistGradientBoostingClassifier
    sk = mlflow.sklearn.load_model(str(model_dir))
    assert isinstance(sk, CalibratedClassifierCV) and sk.method == "sigmoid"
    assert isinstance(sk.estimator.estimator, HistGradientBoostingClassifier)


def test_auto_calibration_logs_its_choice_and_the_card_names_the_map(compose, root):
    """model.calibration=auto: the run tags the setting and the map chosen, logs each
    candidate's out-of-fold Brier score and ECE on the validation recordings, and the card (what predict
    reads) holds the map, never 'auto'."""
    import mlflow
    from gearml.models.card import CALIBRATIONS, ModelCard
    from gearml.training.run import train
    res = train(_cfg(compose, root, "model=hgb", "model.calibration=auto"))
    run = mlflow.MlflowClient(res["tracking_uri"]).get_run(res["run_id"])
    chosen = run.data.tags["calibration.method"]
    assert run.data.tags["calibration"] == "auto" and chosen in CALIBRATIONS
    assert res["calibration"] == chosen and res["calibration_setting"] == "auto"
    cv = {k[len("val_cv_brier_"):]: v for k, v in run.data.metrics.items() if k.startswith("val_cv_brier_")}
    assert "none" in cv and cv[chosen] == min(cv.values()) and "val_cv_ece_none" in run.data.metrics
    model_dir = Path(mlflow.artifacts.download_artifacts(f"runs:/{res['run_id']}/detector",
                                                         tracking_uri=res["tracking_uri"]))
    assert ModelCard.read(model_dir / "extra_files" / "feature_config.json").calibration == chosen


def test_without_calibration_raw_and_calibrated_metrics_agree(compose, root):
    from gearml.training.run import train
    m = train(_cfg(compose, root, "model=hgb", "model.calibration=none"))["metrics"]
    assert m["test_detect_ece_raw"] == m["test_detect_ece"]
    assert m["test_detect_auroc_raw"] == m["test_detect_auroc"] or np.isnan(m["test_detect_auroc"])


# --- trainer.device -------------------------------------------------------------------

@pytest.mark.parametrize("available, setting, device", [
    (False, "auto", "cpu"), (True, "auto", "cuda"), (False, "cpu", "cpu"), (True, "cpu", "cpu"),
    (True, "cuda", "cuda")])
def test_device_resolution(monkeypatch, available, setting, device):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: available)
    assert resolve_device(setting) == device
    fam = CNNFamily.from_config({"channels": [4]}, 0, 1, setting)
    assert fam.device == device and fam.config.device == device


def test_cuda_without_a_gpu_is_a_config_error_naming_the_key(monkeypatch, compose, tmp_path):
    from gearml.training.run import train
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    with pytest.raises(ValueError, match=r"^trainer\.device = 'cuda': torch .* sees no CUDA device"):
        resolve_device("cuda")
    raw = compose("train", ["model=cnn", "trainer.device=cuda", f"data_root={tmp_path}"])
    with pytest.raises(TrainConfigError, match=r"^trainer\.device = 'cuda'"):
        train({**raw, "_cwd": str(tmp_path)})
    assert not any(tmp_path.iterdir())              # before any work: no store, no dataset look-up
    with pytest.raises(TrainConfigError, match=r"^trainer\.device = 'gpu': must be one of"):
        TrainConfig.from_dict(compose("train", ["trainer.device=gpu"]))
    # boosting trains on the CPU: auto is the CPU, an explicit cuda is refused
    assert BoostingFamily.from_config(compose("train", [])["model"], 0, 1, "auto").device == "cpu"
    with pytest.raises(ValueError, match=r"trainer\.device = 'cuda': the boosting family trains on the CPU"):
        BoostingFamily.from_config(compose("train", [])["model"], 0, 1, "cuda")


@pytest.mark.slow   # a command run (about 5 s)
def test_cuda_without_a_gpu_exits_2():
    if torch.cuda.is_available():
        pytest.skip("this machine has a CUDA device")
    r = subprocess.run([sys.executable, "-m", "gearml.train", "model=cnn", "trainer.device=cuda"],
                       capture_output=True, text=True, cwd=REPO, timeout=300)
    assert r.returncode == 2 and "trainer.device = 'cuda'" in r.stderr


def test_cnn_run_logs_its_device_and_a_calibrated_cpu_detector(compose, root):
    """trainer.device=auto on this CPU-only machine trains on the CPU and says so; the
    logged detector loads on the CPU and returns calibrated probabilities (the real CUDA
    path needs a GPU and is not exercised here)."""
    import mlflow
    from gearml.training.run import train
    res = train(_cfg(compose, root, "model=cnn", "model.epochs=2", "model.patience=1", "trainer.device=auto",
                     "features.image.n_freq=32", "features.image.n_time=32"))
    run = mlflow.MlflowClient(res["tracking_uri"]).get_run(res["run_id"])
    expect = "cuda" if torch.cuda.is_available() else "cpu"
    assert run.data.tags["device"] == expect and run.data.params["trainer.device"] == "auto"
    assert res["device"] == expect
    det = mlflow.pyfunc.load_model(f"runs:/{res['run_id']}/detector", model_config={"device": "cpu"})
    x = np.random.default_rng(0).standard_normal((3, 1, 32, 32)).astype(np.float32)
    out = np.asarray(det.predict(x))
    assert out.shape == (3, 2) and np.allclose(out.sum(1), 1, atol=1e-5)
    head = mlflow.pytorch.load_model(f"runs:/{res['run_id']}/detector")
    assert all(t.device.type == "cpu" for t in head.state_dict().values())
