"""Evaluation metrics for detection, grading and pitted-area regression.

All functions take plain arrays; per-recording aggregation (mean probability over a
recording's windows) is done before calling them when windows are used.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from sklearn import metrics as skm

__all__ = ["classification_metrics", "confusion_counts", "detection_metrics", "expected_calibration_error",
           "grading_metrics", "reliability_table",
           "per_group_accuracy", "regression_metrics", "aggregate_by_recording"]


def classification_metrics(y_true, y_pred) -> dict:
    y_true, y_pred = np.asarray(y_true), np.asarray(y_pred)
    return {
        "accuracy": float(skm.accuracy_score(y_true, y_pred)),
        "balanced_accuracy": float(skm.balanced_accuracy_score(y_true, y_pred)),
        "macro_f1": float(skm.f1_score(y_true, y_pred, average="macro", zero_division=0)),
    }


def detection_metrics(y_true, p_faulty, threshold: float = 0.5) -> dict:
    """Binary detection (1 = faulty): threshold metrics plus AUROC of the probability."""
    y_true = np.asarray(y_true).astype(int)
    p = np.asarray(p_faulty, dtype=float)
    out = classification_metrics(y_true, (p >= threshold).astype(int))
    out["auroc"] = float(skm.roc_auc_score(y_true, p)) if len(np.unique(y_true)) == 2 else float("nan")
    out["ece"] = expected_calibration_error(y_true, p)
    return out


#: equal-width probability bins of the reliability diagram and the ECE
N_CALIBRATION_BINS = 10


def reliability_table(y_true, p_faulty, n_bins: int = N_CALIBRATION_BINS) -> pd.DataFrame:
    """Per equal-width bin of P(faulty): ``n``, mean predicted probability and observed
    fraction faulty (the reliability diagram; empty bins left out)."""
    y = np.asarray(y_true).astype(float)
    p = np.clip(np.asarray(p_faulty, dtype=float), 0.0, 1.0)
    b = np.minimum((p * n_bins).astype(int), n_bins - 1)
    rows = [{"bin": k, "lo": k / n_bins, "hi": (k + 1) / n_bins, "n": int(np.sum(b == k)),
             "p_mean": float(p[b == k].mean()), "faulty_fraction": float(y[b == k].mean())}
            for k in range(n_bins) if np.any(b == k)]
    return pd.DataFrame(rows, columns=["bin", "lo", "hi", "n", "p_mean", "faulty_fraction"])


def expected_calibration_error(y_true, p_faulty, n_bins: int = N_CALIBRATION_BINS) -> float:
    """ECE = Σ_bins (n_b / N) |observed faulty fraction - mean P(faulty)| over equal-width bins
    (Naeini, Cooper & Hauskrecht 2015; Guo et al. 2017). NaN for no recordings."""
    t = reliability_table(y_true, p_faulty, n_bins)
    if t.empty:
        return float("nan")
    return float(np.sum(t.n * np.abs(t.faulty_fraction - t.p_mean)) / t.n.sum())


def confusion_counts(y_true, p_faulty, threshold: float = 0.5) -> dict:
    """Binary confusion matrix at ``threshold`` as counts: ``tn, fp, fn, tp`` (1 = faulty)."""
    pred = (np.asarray(p_faulty, dtype=float) >= threshold).astype(int)
    cm = skm.confusion_matrix(np.asarray(y_true).astype(int), pred, labels=[0, 1])
    return dict(zip(("tn", "fp", "fn", "tp"), (int(v) for v in cm.ravel())))


def grading_metrics(y_true, y_pred) -> dict:
    """Ordinal grades: classification metrics plus mean absolute grade error."""
    out = classification_metrics(y_true, y_pred)
    out["grade_mae"] = float(np.mean(np.abs(np.asarray(y_true, float) - np.asarray(y_pred, float))))
    return out


def regression_metrics(y_true, y_pred) -> dict:
    y_true, y_pred = np.asarray(y_true, float), np.asarray(y_pred, float)
    return {"area_mae": float(np.mean(np.abs(y_true - y_pred))),
            "area_rmse": float(np.sqrt(np.mean((y_true - y_pred) ** 2)))}


def per_group_accuracy(y_true, y_pred, groups: pd.DataFrame) -> pd.DataFrame:
    """Accuracy and count per combination of the ``groups`` columns (e.g. speed x torque)."""
    df = groups.copy()
    df["correct"] = np.asarray(y_true) == np.asarray(y_pred)
    return (df.groupby(list(groups.columns), dropna=False).correct
            .agg(accuracy="mean", n="size").reset_index())


def aggregate_by_recording(recording_id, proba: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean class probabilities over each recording's windows: (unique ids, proba)."""
    rid = pd.Series(np.asarray(recording_id))
    df = pd.DataFrame(np.asarray(proba, dtype=float))
    df["rid"] = rid.values
    g = df.groupby("rid", sort=False).mean()
    return g.index.to_numpy(), g.to_numpy()
