"""What a training run logs beside its metrics and models: the test-split evaluation plots
and tables (:mod:`gearml.training.run`)."""

from __future__ import annotations

import tempfile
from pathlib import Path

from gearml.plots.ml import condition_heatmap_figure, confusion_figure, reliability_figure, roc_figure

__all__ = ["log_evaluation_artifacts"]

def log_evaluation_artifacts(ev: dict, grade_names, baseline_roc=None) -> None:
    """Confusion matrices, ROC (beside the threshold baseline's), per-condition accuracy
    heat maps and the per-condition / per-SNR / prediction tables of one evaluation
    (:func:`gearml.models.evaluation.evaluate_predictions`), into the active run."""
    import mlflow   # lazy: about 2 s to import, and only a run logging needs it
    mlflow.log_figure(confusion_figure(ev["confusion_detect"], ["healthy", "faulty"],
                                       "detection, test recordings"), "plots/confusion_detect.png")
    mlflow.log_figure(confusion_figure(ev["confusion_grade"], grade_names,
                                       "grade, test recordings"), "plots/confusion_grade.png")
    if "roc" in ev:
        curves = {"model": ev["roc"]}
        if baseline_roc is not None:
            curves["RMS/kurtosis threshold"] = baseline_roc
        mlflow.log_figure(roc_figure(curves), "plots/roc_detect.png")
    if "reliability" in ev:
        mlflow.log_figure(reliability_figure(ev["reliability"], ev["recording"]["detect"]["ece"],
                                             raw=ev.get("reliability_raw")),
                          "plots/reliability_detect.png")
    pc = ev["per_condition"].rename(columns={"detect_accuracy": "accuracy"})
    mlflow.log_figure(condition_heatmap_figure(pc, "detection accuracy per condition (test)"),
                      "plots/accuracy_per_condition_detect.png")
    pg = ev["per_condition"].rename(columns={"grade_accuracy": "accuracy"})
    mlflow.log_figure(condition_heatmap_figure(pg, "grade accuracy per condition (test)"),
                      "plots/accuracy_per_condition_grade.png")
    with tempfile.TemporaryDirectory() as tmp:
        for name in ("per_condition", "per_snr"):
            p = Path(tmp) / f"{name}.csv"
            ev[name].to_csv(p, index=False)
            mlflow.log_artifact(str(p), "tables")
        p = Path(tmp) / "test_predictions.parquet"
        ev["predictions"].to_parquet(p, index=False)
        mlflow.log_artifact(str(p), "tables")
        if "onset" in ev:
            p = Path(tmp) / "onset.csv"
            ev["onset"].to_csv(p, index=False)
            mlflow.log_artifact(str(p), "tables")
