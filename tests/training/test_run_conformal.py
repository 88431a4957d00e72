"""python -m gearml.train fits conformal grade sets and area intervals after the model: on
held-out calibration units when the split has them (never a training or test unit), else
on the validation split; logged beside the grader, on the card, as metrics and a plot."""

import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from gearml.datasets.splits import CALIBRATION
from gearml.datasets.store import open_dataset
from gearml.models.card import ModelCard
from gearml.models.conformal import CONFORMAL_FILE, ConformalPredictor
from gearml.tracking.conventions import use_tracking_uri


def _artifacts(res, path):
    import mlflow
    use_tracking_uri(res["tracking_uri"])
    return Path(mlflow.artifacts.download_artifacts(run_id=res["run_id"], artifact_path=path,
                                                    tracking_uri=res["tracking_uri"]))


def test_session_run_carries_val_calibrated_conformal(trained_models):
    """experiment=train_ci splits by condition: no calibration units, so the validation seeds."""
    import mlflow
    res = trained_models["hgb"]
    m = res["metrics"]
    for k in ("test_conformal_set_coverage", "test_conformal_mean_set_size", "test_conformal_area_coverage",
              "test_conformal_mean_area_width", "cal_conformal_set_coverage"):
        assert k in m and np.isfinite(m[k]), k
    grader = _artifacts(res, "grader") / "extra_files"
    card = ModelCard.read(grader / "feature_config.json")
    cp = ConformalPredictor.read(grader / CONFORMAL_FILE)
    assert card.conformal.split == cp.split == "val" and card.conformal.coverage == 0.9
    assert card.conformal.n_units is None and card.conformal.n_recordings == cp.n_recordings > 0
    assert card.conformal.test_set_coverage == pytest.approx(m["test_conformal_set_coverage"])
    assert card.conformal.date[:4].isdigit()
    detector_card = ModelCard.read(_artifacts(res, "detector") / "extra_files" / "feature_config.json")
    assert detector_card.conformal == card.conformal
    client = mlflow.MlflowClient(res["tracking_uri"])
    plots = {a.path for a in client.list_artifacts(res["run_id"], "plots")}
    assert {"plots/conformal_coverage_by_snr.png", "plots/reliability_detect.png"} <= plots
    table = pd.read_csv(_artifacts(res, "tables") / "conformal_coverage.csv")
    assert set(table.split) == {"test", "val"} and "all" in set(table.snr_db.astype(str))


def test_calibration_units_are_held_out_of_training_and_test(compose, ci_units_root, tmp_path):
    import mlflow
    from gearml.training.run import TrainConfigError, train
    root = tmp_path / "root"
    shutil.copytree(ci_units_root, root)
    over = ["data=demo_units", "data.dataset=${data_root}/datasets/ci_units", f"data_root={root}",
            f"logger.tracking_uri=sqlite:///{root}/mlflow.db", "features.baseline=true",
            "features.tsa_angle=speed", "model.n_estimators=20", "trainer.progress=false",
            "logger.register=false"]
    cfg = compose("train", [*over, "data.split.calibration_fraction=0.25"])
    cfg["_cwd"] = str(root)
    res = train(cfg)
    man = open_dataset(root / "datasets/ci_units").manifest
    from gearml.datasets.config import SplitConfig
    split = SplitConfig(by="unit", test_fraction=0.25, val_fraction=0.25, calibration_fraction=0.25).assign(man)
    cal_units = set(man.unit_id[split == CALIBRATION])
    assert len(cal_units) == 1
    assert not cal_units & set(man.unit_id[split.isin(["train", "val", "test"])])
    preds = pd.read_parquet(_artifacts(res, "tables") / "test_predictions.parquet")
    assert not set(man.set_index("recording_id").loc[preds.recording_id, "unit_id"]) & cal_units
    card = ModelCard.read(_artifacts(res, "grader") / "extra_files" / "feature_config.json")
    n_cal = int(((split == CALIBRATION) & ~man.baseline.astype(bool)).sum())
    assert card.conformal.split == "calibration" and card.conformal.n_units == 1
    assert card.conformal.n_recordings == n_cal
    run = mlflow.MlflowClient(res["tracking_uri"]).get_run(res["run_id"])
    assert run.data.params["n_calibration_recordings"] == str(int((split == CALIBRATION).sum()))
    assert json.loads(run.data.params["grades"])
    # asking for calibration units the split does not have is a config error naming the setting
    bad = compose("train", [*over, "conformal.split=calibration"])
    bad["_cwd"] = str(root)
    with pytest.raises(TrainConfigError, match="conformal.split = 'calibration'.*data.split.calibration_fraction"):
        train(bad)
    # coverage null: no conformal prediction at all
    off = compose("train", [*over, "conformal.coverage=null"])
    off["_cwd"] = str(root)
    res = train(off)
    grader = _artifacts(res, "grader") / "extra_files"
    assert not (grader / CONFORMAL_FILE).exists() and ModelCard.read(grader / "feature_config.json").conformal is None
    assert not any(k.startswith("test_conformal") for k in res["metrics"])
