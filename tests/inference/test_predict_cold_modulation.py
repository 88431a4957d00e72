"""A cold model with the learned statistics (``features.modulation=true features.baseline=false``):
its subspace fitted on each training recording's own TSA residual, and ``gearml.predict``
scoring real files with no baseline, with the inputs it was trained on."""

from __future__ import annotations

from pathlib import Path

import mlflow
import numpy as np
import pandas as pd
import pytest

from gearml.inference.predict import PredictConfigError, predict
from predict_setup import _cfg, units_model_files


@pytest.fixture(scope="module")
def cold_model(ci_units_root, tmp_path_factory):
    """A cold boosting model with the learned cold statistics, trained on a copy of the
    session's ci_units, and every recording written as an NPZ file (accel, tach, speed):
    ``<root>/files/<unit>/<recording_id>.npz``."""
    root = tmp_path_factory.mktemp("cold_modulation")
    res, ds, test_pred = units_model_files(ci_units_root, root, ["features.baseline=false", "features.modulation=true"],
                                           lambda row: row["unit_id"])
    return root, res, ds, test_pred


def _detector(res):
    return f"models:/gearml-detector/{res['registered']['gearml-detector']}"


def test_the_cold_subspace_is_fitted_on_own_residuals_and_its_statistics_are_inputs(cold_model):
    """The card says cold and carries the subspace (fitted on the training units' severe
    recordings, their own TSA residuals: the run says so); the detector's inputs hold the cold
    statistics and no baseline-relative column."""
    from gearml.models.card import ModelCard
    root, res, ds, _ = cold_model
    det = mlflow.pyfunc.load_model(_detector(res))
    cols = {c.name for c in det.metadata.get_input_schema().inputs}
    assert {"tsa_mod_z_max", "tsa_mf_z_max"} <= cols and not any(c.startswith("rel_") for c in cols)
    assert not {"tsa_mod_tooth", "tsa_mf_tooth"} & cols
    card = ModelCard.read(Path(mlflow.artifacts.download_artifacts(_detector(res))) / "extra_files"
                          / "feature_config.json")
    run = mlflow.MlflowClient(res["tracking_uri"]).get_run(res["run_id"])
    assert card.monitoring == "cold" and card.modulation is not None
    assert run.data.params["modulation.fitted_on"] == "own residual"
    assert card.modulation["n_fitted"] == int(run.data.params["modulation.n_fitted"]) >= 2


def test_files_score_without_a_baseline_as_in_training(cold_model, tmp_path):
    """A held-out unit's files, no baseline given: every row ok and P(faulty) the training
    run's test prediction for the same recording; a baseline is refused (the model is cold)."""
    root, res, ds, test_pred = cold_model
    unit = ds.manifest.set_index("recording_id").loc[test_pred.recording_id.iloc[0], "unit_id"]
    cfg = _cfg(root, res, root / "files" / unit, tmp_path / "p.parquet", model_uri=_detector(res), grader_uri=None,
               channels={"acceleration": "accel", "tach": "tach", "speed": "speed"})
    assert predict(cfg) == 0
    out = pd.read_parquet(tmp_path / "p.parquet")
    assert (out.status == "ok").all(), out[["file", "error"]]
    out["recording_id"] = out.file.map(lambda f: Path(f).stem)
    both = out.merge(test_pred[["recording_id", "p_faulty"]], on="recording_id", suffixes=("", "_train"))
    assert len(both) == len(test_pred[test_pred.recording_id.isin(out.recording_id)]) >= 2
    np.testing.assert_allclose(both.p_faulty, both.p_faulty_train, rtol=1e-6, atol=1e-9)
    with pytest.raises(PredictConfigError, match="takes no baseline"):
        predict({**cfg, "output": str(tmp_path / "q.parquet"), "baseline": str(root / "files" / unit)})
