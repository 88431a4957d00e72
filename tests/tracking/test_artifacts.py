"""gearml.tracking.artifacts: the evaluation plots and tables a training run logs."""

import numpy as np
import pandas as pd

from gearml.models.evaluation import evaluate_predictions
from gearml.models.family import Predictions
from gearml.tracking.artifacts import log_evaluation_artifacts
from gearml.tracking.conventions import use_tracking_uri


def _ev():
    rows = pd.DataFrame({"recording_id": ["a", "b", "c", "d"],
                         "fault_type": ["healthy", "healthy", "pitting", "pitting"], "grade": [0, 0, 1, 1],
                         "grade_name": ["healthy", "healthy", "severe", "severe"],
                         "pitted_area_fraction": [0.0, 0.0, 0.2, 0.2], "speed_rpm": [300.0, 500.0, 300.0, 500.0],
                         "torque_nm": [10.0] * 4, "snr_db": [20.0, np.nan, 20.0, np.nan]})
    pred = Predictions(np.array([0.1, 0.6, 0.7, 0.9]), np.array([[0.9, 0.1], [0.6, 0.4], [0.3, 0.7], [0.2, 0.8]]),
                       np.array([0.0, 0.05, 0.15, 0.2]))
    return evaluate_predictions(rows, pred, (0, 1), ("healthy", "severe"))


def _logged(tmp_path, ev, **kw):
    import mlflow
    use_tracking_uri(f"sqlite:///{tmp_path / 'mlflow.db'}")
    mlflow.set_experiment("artifacts-test")
    with mlflow.start_run() as run:
        log_evaluation_artifacts(ev, ["healthy", "severe"], **kw)
    client = mlflow.MlflowClient()
    return {f.path for d in ("plots", "tables") for f in client.list_artifacts(run.info.run_id, d)}


def test_plots_and_tables_of_one_evaluation(tmp_path):
    ev = _ev()
    assert "roc" in ev
    assert _logged(tmp_path, ev, baseline_roc=(np.array([0, 1.0]), np.array([0, 1.0]), 0.5)) == {
        "plots/confusion_detect.png", "plots/confusion_grade.png", "plots/roc_detect.png",
        "plots/reliability_detect.png",
        "plots/accuracy_per_condition_detect.png", "plots/accuracy_per_condition_grade.png",
        "tables/per_condition.csv", "tables/per_snr.csv", "tables/test_predictions.parquet"}


def test_no_roc_without_both_classes(tmp_path):
    ev = _ev()
    del ev["roc"]
    assert "plots/roc_detect.png" not in _logged(tmp_path, ev)
