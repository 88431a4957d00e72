"""Labels and test metrics shared by every model family.

A family predicts :class:`~gearml.models.family.Predictions` (P(faulty), grade
probabilities, pitted area) for the windows it is given; :func:`evaluate_predictions`
scores them per window and per recording (window probabilities averaged), :func:`choose_threshold` picks the detection
threshold on the validation split, and :func:`baseline_metrics` scores the two trivial
baselines on the same test recordings.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from sklearn.metrics import confusion_matrix, roc_curve

from gearml.datasets.feature_cache import LABEL_COLUMNS
from gearml.models import metrics as M
from gearml.models.baselines import MajorityClassifier, ThresholdDetector
from gearml.models.family import Predictions, TaskLabels

__all__ = ["NON_FEATURE_COLUMNS", "ONSET_FALSE_ALARM_RATE", "baseline_metrics", "choose_threshold",
           "onset_summary", "onset_table", "onset_threshold",
           "evaluate_predictions", "feature_columns", "flat_metrics", "task_labels"]

# a sector index (which tooth) is a location, not evidence of a fault
NON_FEATURE_COLUMNS = set(LABEL_COLUMNS) | {"window", "split", "rel_sector_argmax", "rel_wheel_sector_argmax",
                                               "rel_mod_tooth", "rel_mf_tooth", "tsa_mod_tooth", "tsa_mf_tooth"}


def feature_columns(table: pd.DataFrame) -> list[str]:
    """Numeric feature columns of a scalar table (labels and bookkeeping excluded)."""
    return [c for c in table.columns if c not in NON_FEATURE_COLUMNS
            and pd.api.types.is_numeric_dtype(table[c])]


def task_labels(df: pd.DataFrame, grades) -> TaskLabels:
    """Targets of the rows of ``df`` (manifest label columns); ``grades``: the run's grades."""
    grade_index = {g: i for i, g in enumerate(grades)}
    return TaskLabels(detect=(df.fault_type != "healthy").to_numpy().astype(int),
                      grade=df.grade.map(grade_index).fillna(-1).to_numpy().astype(int),
                      area=df.pitted_area_fraction.to_numpy(dtype=float))


def evaluate_predictions(rows: pd.DataFrame, pred: Predictions, grades, grade_names,
                         threshold: float = 0.5) -> dict:
    """Per-recording and per-window test metrics. ``rows``: one per window (labels).
    ``threshold`` on P(faulty) is the one chosen on the validation split."""
    y = task_labels(rows, grades)
    out: dict = {"window": {}, "recording": {}}
    out["window"]["detect"] = M.detection_metrics(y.detect, pred.p_faulty, threshold)
    gmask = y.grade >= 0
    out["window"]["grade"] = M.grading_metrics(y.grade[gmask], pred.grade_proba[gmask].argmax(1))
    # per recording: mean probabilities over its windows
    rid = rows.recording_id.to_numpy()
    stacked = np.column_stack([pred.p_faulty, pred.grade_proba, pred.area])
    ids, agg = M.aggregate_by_recording(rid, stacked)
    rec = rows.drop_duplicates("recording_id").set_index("recording_id").loc[ids].reset_index()
    yr = task_labels(rec, grades)
    pr_det, pr_grade, pr_area = agg[:, 0], agg[:, 1:-1], agg[:, -1]
    out["recording"]["detect"] = M.detection_metrics(yr.detect, pr_det, threshold)
    gm = yr.grade >= 0
    pred_grade = pr_grade.argmax(1)
    out["recording"]["grade"] = M.grading_metrics(yr.grade[gm], pred_grade[gm])
    out["recording"]["area"] = M.regression_metrics(yr.area, pr_area)
    out["confusion_detect"] = confusion_matrix(yr.detect, (pr_det >= threshold).astype(int), labels=[0, 1])
    out["confusion_grade"] = confusion_matrix(yr.grade[gm], pred_grade[gm], labels=list(range(len(grades))))
    if len(np.unique(yr.detect)) == 2:
        fpr, tpr, _ = roc_curve(yr.detect, pr_det)
        out["roc"] = (fpr, tpr, out["recording"]["detect"]["auroc"])
    out["reliability"] = M.reliability_table(yr.detect, pr_det)
    rec = rec.assign(p_faulty=pr_det, pred_grade=[grades[i] for i in pred_grade],
                     pred_grade_name=[grade_names[i] for i in pred_grade], pred_area=pr_area,
                     correct_detect=(pr_det >= threshold).astype(int) == yr.detect,
                     correct_grade=np.where(gm, pred_grade == yr.grade, False))
    out["predictions"] = rec
    out["per_condition"] = (rec.groupby(["speed_rpm", "torque_nm"])
                            .agg(detect_accuracy=("correct_detect", "mean"),
                                 grade_accuracy=("correct_grade", "mean"), n=("recording_id", "size"))
                            .reset_index())
    out["per_snr"] = (rec.assign(snr_db=rec.snr_db.fillna(np.inf)).groupby("snr_db")
                      .agg(detect_accuracy=("correct_detect", "mean"),
                           grade_accuracy=("correct_grade", "mean"), n=("recording_id", "size"))
                      .reset_index())
    if "unit_id" in rec and "state" in rec:
        out["onset"] = onset_table(rec)
        out["recording"]["onset"] = onset_summary(out["onset"])
    return out


#: false alarms per healthy recording at which onset is read (the issue's 1 per 100)
ONSET_FALSE_ALARM_RATE = 0.01


def onset_threshold(p_healthy, false_alarm_rate: float = ONSET_FALSE_ALARM_RATE) -> float:
    """The P(faulty) threshold that ``false_alarm_rate`` of the healthy recordings exceed: their
    ``1 - rate`` quantile (linear interpolation; with fewer than ``1 / rate`` healthy recordings
    this is about their maximum, so the rate is only bounded by ``1 / n``)."""
    p = np.asarray(p_healthy, dtype=float)
    if p.size == 0:
        raise ValueError("onset needs healthy recordings to set the false-alarm threshold")
    return float(np.quantile(p, 1.0 - false_alarm_rate))


def onset_table(rec: pd.DataFrame, false_alarm_rate: float = ONSET_FALSE_ALARM_RATE) -> pd.DataFrame:
    """Per test unit (``rec``: one row per recording with ``unit_id``, ``state``,
    ``pitted_area_fraction``, ``grade``, ``p_faulty``, ``snr_db``): the first state at which
    the detector fires -- any recording of the state above :func:`onset_threshold` of the
    healthy recordings of all test units -- and the pitted area then. A healthy state that
    fires is a false alarm (``false_alarm`` true, area 0); a unit that never fires has NaN."""
    thr = onset_threshold(rec.p_faulty[rec.grade == 0], false_alarm_rate)
    rows = []
    for uid, g in rec.groupby("unit_id", sort=True):
        fired = g[g.p_faulty > thr].sort_values("state")
        first = fired.iloc[0] if len(fired) else None
        rows.append({"unit_id": uid, "snr_db": g.snr_db.iloc[0], "threshold": thr,
                     "onset_state": np.nan if first is None else int(first.state),
                     "onset_area_fraction": np.nan if first is None else float(first.pitted_area_fraction),
                     "false_alarm": bool(first is not None and first.grade == 0),
                     "first_faulty_area_fraction": float(g.pitted_area_fraction[g.grade > 0].min())
                     if (g.grade > 0).any() else np.nan})
    return pd.DataFrame(rows)


def onset_summary(onset: pd.DataFrame, area: float = 0.10) -> dict[str, float]:
    """``area_median`` (pitted area at onset over the units that fired on a fault),
    ``before_10pct_fraction`` (units detected on a fault before ``area``), ``missed_fraction``,
    ``false_alarm_fraction`` (units whose first alarm was on a healthy state)."""
    hit = onset[~onset.false_alarm & onset.onset_area_fraction.notna()]
    n = max(len(onset), 1)
    return {"area_median": float(hit.onset_area_fraction.median()) if len(hit) else float("nan"),
            "before_10pct_fraction": float(np.sum(hit.onset_area_fraction < area)) / n,
            "missed_fraction": float(onset.onset_area_fraction.isna().sum()) / n,
            "false_alarm_fraction": float(onset.false_alarm.sum()) / n}


def choose_threshold(rows: pd.DataFrame, p_faulty: np.ndarray) -> float:
    """P(faulty) threshold that maximises per-recording balanced accuracy on ``rows``
    (the validation split: model selection, never the test split)."""
    y = (rows.fault_type != "healthy").to_numpy().astype(int)
    ids, agg = M.aggregate_by_recording(rows.recording_id.to_numpy(), p_faulty[:, None])
    yr = pd.Series(y, index=rows.recording_id.to_numpy()).groupby(level=0).first().loc[ids].to_numpy()
    if len(np.unique(yr)) < 2:
        return 0.5
    cand = np.unique(np.concatenate([agg[:, 0], [0.5]]))
    best = max(cand, key=lambda t: (M.detection_metrics(yr, agg[:, 0], t)["balanced_accuracy"], -abs(t - 0.5)))
    # midway to the next candidate, so the cut is not on a validation score
    above = cand[cand > best]
    return float(0.5 * (best + above[0])) if above.size and best != 0.5 else float(best)


def flat_metrics(ev: dict, prefix: str) -> dict[str, float]:
    """``{prefix}{task}_{metric}`` per recording and ``{prefix}window_{task}_{metric}``."""
    out = {}
    for level, tasks in (("", ev["recording"]), ("window_", ev["window"])):
        for task, vals in tasks.items():
            for k, v in vals.items():
                out[f"{prefix}{level}{task}_{k}"] = float(v)
    return out


def baseline_metrics(train: pd.DataFrame, test: pd.DataFrame, grades, grade_names) -> dict:
    """Majority class and an RMS/kurtosis threshold detector, same test recordings."""
    y = task_labels(train, grades)
    out = {}
    maj_d = MajorityClassifier().fit(train, y.detect)
    gmask = y.grade >= 0
    maj_g = MajorityClassifier().fit(train[gmask], y.grade[gmask])
    p_grade = np.zeros((len(test), len(grades)))
    p_grade[:, maj_g.classes_] = maj_g.predict_proba(test)
    mean_area = np.full(len(test), train.pitted_area_fraction.mean())
    p_det = (maj_d.predict_proba(test)[:, -1] if len(maj_d.classes_) > 1
             else np.full(len(test), float(maj_d.classes_[0])))
    ev = evaluate_predictions(test, Predictions(p_det, p_grade, mean_area), grades, grade_names)
    out.update(flat_metrics(ev, "baseline_majority_"))
    thr = ThresholdDetector(("time_rms", "time_kurtosis")).fit(train, y.detect)
    ev = evaluate_predictions(test, Predictions(thr.predict_proba(test)[:, 1], p_grade, mean_area),
                              grades, grade_names)
    out.update({k: v for k, v in flat_metrics(ev, "baseline_threshold_").items() if "_detect_" in k})
    out["baseline_threshold_feature"] = thr.feature_
    out["baseline_threshold_roc"] = ev.get("roc")  # for the ROC plot beside the model
    return out
