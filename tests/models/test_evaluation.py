"""gearml.models.evaluation: labels, per-window and per-recording test metrics, the
validation threshold and the trivial baselines, against values worked out by hand."""

import numpy as np
import pandas as pd
import pytest

from gearml.models.evaluation import (
    baseline_metrics,
    choose_threshold,
    evaluate_predictions,
    feature_columns,
    flat_metrics,
    task_labels,
)
from gearml.models.family import Predictions

GRADES, NAMES = (0, 1), ("healthy", "severe")


def _rows():
    """Five windows of three recordings: r1 healthy (2 windows, 300 rpm, 20 dB), r2 pitted
    (2 windows, 300 rpm, noise-free), r3 pitted (1 window, 500 rpm, 20 dB)."""
    return pd.DataFrame({
        "recording_id": ["r1", "r1", "r2", "r2", "r3"],
        "fault_type": ["healthy", "healthy", "pitting", "pitting", "pitting"],
        "grade": [0, 0, 1, 1, 1], "grade_name": ["healthy", "healthy", "severe", "severe", "severe"],
        "pitted_area_fraction": [0.0, 0.0, 0.2, 0.2, 0.3],
        "speed_rpm": [300.0, 300.0, 300.0, 300.0, 500.0], "torque_nm": [10.0] * 5,
        "snr_db": [20.0, 20.0, np.nan, np.nan, 20.0]})


def _pred():
    # per recording (window means): P(faulty) r1 0.3, r2 0.7, r3 0.4;
    # grade probabilities r1 [0.8, 0.2], r2 [0.3, 0.7], r3 [0.6, 0.4]; area r1 0.01, r2 0.15, r3 0.3
    return Predictions(p_faulty=np.array([0.2, 0.4, 0.6, 0.8, 0.4]),
                       grade_proba=np.array([[0.9, 0.1], [0.7, 0.3], [0.4, 0.6], [0.2, 0.8], [0.6, 0.4]]),
                       area=np.array([0.0, 0.02, 0.1, 0.2, 0.3]))


def test_feature_columns_keep_numeric_features_only():
    t = pd.DataFrame({"recording_id": ["a"], "window": [0], "split": ["train"], "grade": [1],
                      "speed_rpm": [300.0], "time_rms": [1.5], "time_kurtosis": [3], "note": ["x"]})
    assert feature_columns(t) == ["time_rms", "time_kurtosis"]


def test_task_labels_index_the_run_grades_and_mark_others_unscored():
    df = pd.DataFrame({"fault_type": ["healthy", "pitting", "pitting"], "grade": [0, 2, 1],
                       "pitted_area_fraction": [0.0, 0.25, 0.1]})
    y = task_labels(df, (0, 2))
    np.testing.assert_array_equal(y.detect, [0, 1, 1])
    np.testing.assert_array_equal(y.grade, [0, 1, -1])        # grade 1 is not one of the run's
    np.testing.assert_array_equal(y.area, [0.0, 0.25, 0.1])


def test_evaluate_predictions_per_window_and_per_recording():
    ev = evaluate_predictions(_rows(), _pred(), GRADES, NAMES, threshold=0.5)
    w = ev["window"]["detect"]        # windows y [0 0 1 1 1], called [0 0 1 1 0]
    assert w["accuracy"] == pytest.approx(4 / 5) and w["balanced_accuracy"] == pytest.approx((1 + 2 / 3) / 2)
    r = ev["recording"]["detect"]     # recordings y [0 1 1], P [0.3 0.7 0.4] -> called [0 1 0]
    assert r["accuracy"] == pytest.approx(2 / 3) and r["balanced_accuracy"] == pytest.approx(0.75)
    assert r["auroc"] == pytest.approx(1.0)                     # 0.3 below both faulty scores
    g = ev["recording"]["grade"]      # grades [0 1 1], argmax [0 1 0]
    assert g["accuracy"] == pytest.approx(2 / 3) and g["grade_mae"] == pytest.approx(1 / 3)
    a = ev["recording"]["area"]       # true [0 0.2 0.3], predicted [0.01 0.15 0.3]
    assert a["area_mae"] == pytest.approx(0.02)
    assert a["area_rmse"] == pytest.approx(np.sqrt((0.01**2 + 0.05**2) / 3))
    np.testing.assert_array_equal(ev["confusion_detect"], [[1, 0], [1, 1]])
    np.testing.assert_array_equal(ev["confusion_grade"], [[1, 0], [1, 1]])
    fpr, tpr, auc = ev["roc"]
    assert auc == pytest.approx(1.0) and fpr[0] == 0.0 and tpr[-1] == 1.0
    p = ev["predictions"].set_index("recording_id")
    np.testing.assert_allclose(p.loc[["r1", "r2", "r3"], "p_faulty"], [0.3, 0.7, 0.4])
    np.testing.assert_allclose(p.loc[["r1", "r2", "r3"], "pred_area"], [0.01, 0.15, 0.3])
    assert list(p.pred_grade_name) == ["healthy", "severe", "healthy"]
    assert list(p.correct_detect) == [True, True, False] and list(p.correct_grade) == [True, True, False]
    pc = ev["per_condition"].set_index(["speed_rpm", "torque_nm"])
    assert pc.loc[(300.0, 10.0)].tolist() == [1.0, 1.0, 2] and pc.loc[(500.0, 10.0)].tolist() == [0.0, 0.0, 1]
    ps = ev["per_snr"].set_index("snr_db")          # the noise-free recording is snr inf
    assert ps.loc[20.0, "detect_accuracy"] == 0.5 and ps.loc[20.0, "n"] == 2
    assert ps.loc[np.inf, "detect_accuracy"] == 1.0 and ps.loc[np.inf, "n"] == 1


@pytest.mark.filterwarnings("ignore:y_pred contains classes not in y_true")   # one class only
def test_evaluate_predictions_without_both_classes_has_no_roc():
    rows = _rows().iloc[2:].reset_index(drop=True)            # pitted recordings only
    pred = _pred()
    ev = evaluate_predictions(rows, Predictions(pred.p_faulty[2:], pred.grade_proba[2:], pred.area[2:]),
                              GRADES, NAMES)
    assert "roc" not in ev and np.isnan(ev["recording"]["detect"]["auroc"])


def _val(p_by_recording):
    """Validation windows: two per recording, whose mean is the given P(faulty)."""
    ids, ft, p = [], [], []
    for rid, (fault, pr) in p_by_recording.items():
        ids += [rid, rid]
        ft += [fault, fault]
        p += [pr - 0.05, pr + 0.05]
    return pd.DataFrame({"recording_id": ids, "fault_type": ft}), np.array(p)


def test_choose_threshold_midway_above_the_best_validation_score():
    # recordings' P: healthy 0.6, 0.7; faulty 0.9, 0.95. Balanced accuracy of "P >= t":
    # t = 0.5, 0.6: 0.5; 0.7: 0.75; 0.9: 1.0; 0.95: 0.75 -> best 0.9, returned midway to 0.95
    rows, p = _val({"h1": ("healthy", 0.6), "h2": ("healthy", 0.7),
                    "f1": ("pitting", 0.9), "f2": ("pitting", 0.95)})
    assert choose_threshold(rows, p) == pytest.approx(0.925)


def test_choose_threshold_prefers_one_half_on_a_tie_and_with_one_class():
    # healthy 0.1, 0.3; faulty 0.6, 0.8: t = 0.5 and t = 0.6 both separate -> 0.5 (nearest 1/2)
    rows, p = _val({"h1": ("healthy", 0.1), "h2": ("healthy", 0.3),
                    "f1": ("pitting", 0.6), "f2": ("pitting", 0.8)})
    assert choose_threshold(rows, p) == 0.5
    rows, p = _val({"f1": ("pitting", 0.2), "f2": ("pitting", 0.9)})
    assert choose_threshold(rows, p) == 0.5


def test_flat_metrics_names():
    ev = {"recording": {"detect": {"auroc": 1, "accuracy": 0.5}, "area": {"area_mae": 0.25}},
          "window": {"grade": {"accuracy": 0.75}}}
    assert flat_metrics(ev, "test_") == {"test_detect_auroc": 1.0, "test_detect_accuracy": 0.5,
                                         "test_area_area_mae": 0.25, "test_window_grade_accuracy": 0.75}


def test_baseline_metrics_majority_and_threshold_detector():
    # train: 1 healthy (rms 1), 3 pitted (rms 3, 3.5, 4); kurtosis carries nothing
    train = pd.DataFrame({"recording_id": ["a", "b", "c", "d"],
                          "fault_type": ["healthy", "pitting", "pitting", "pitting"], "grade": [0, 1, 1, 1],
                          "pitted_area_fraction": [0.0, 0.2, 0.2, 0.4], "time_rms": [1.0, 3.0, 3.5, 4.0],
                          "time_kurtosis": [3.0] * 4})
    test = _rows().assign(time_rms=[1.1, 0.9, 3.2, 3.8, 3.6], time_kurtosis=3.0)
    m = baseline_metrics(train, test, GRADES, NAMES)
    # majority: P(faulty) = prior 0.75 everywhere -> every recording called faulty
    assert m["baseline_majority_detect_accuracy"] == pytest.approx(2 / 3)
    assert m["baseline_majority_detect_balanced_accuracy"] == pytest.approx(0.5)
    assert m["baseline_majority_grade_accuracy"] == pytest.approx(2 / 3)     # always "severe"
    # area: the training mean 0.2 for all; test recordings 0, 0.2, 0.3
    assert m["baseline_majority_area_area_mae"] == pytest.approx((0.2 + 0.0 + 0.1) / 3)
    # the threshold detector separates on RMS and reports detection metrics only
    assert m["baseline_threshold_feature"] == "time_rms"
    assert m["baseline_threshold_detect_balanced_accuracy"] == pytest.approx(1.0)
    assert not any(k.startswith("baseline_threshold_") and "_grade_" in k for k in m)
    fpr, tpr, auc = m["baseline_threshold_roc"]
    assert auc == pytest.approx(1.0)


def test_onset_is_the_first_state_above_the_false_alarm_threshold():
    """Four units over healthy states 0-1 and pitted states 2-4 (areas 0.05, 0.12, 0.25).
    Healthy scores are 0.1 but one 0.5, so the 99 % quantile threshold is 0.472: unit a fires
    at its first pitted state, b at its last, c never, d on a healthy state (a false alarm)."""
    import pandas as pd
    from gearml.models.evaluation import onset_summary, onset_table, onset_threshold
    areas = [0.0, 0.0, 0.05, 0.12, 0.25]
    p = {"a": [0.1, 0.1, 0.9, 0.9, 0.9], "b": [0.1, 0.1, 0.2, 0.3, 0.95], "c": [0.1, 0.1, 0.2, 0.2, 0.2],
         "d": [0.1, 0.5, 0.9, 0.9, 0.9]}
    rec = pd.DataFrame([{"unit_id": u, "state": s, "pitted_area_fraction": areas[s], "grade": int(areas[s] > 0),
                         "p_faulty": v, "snr_db": 20.0} for u, ps in p.items() for s, v in enumerate(ps)])
    assert onset_threshold(rec.p_faulty[rec.grade == 0]) == pytest.approx(0.1 + 0.93 * 0.4)
    t = onset_table(rec).set_index("unit_id")
    assert t.loc["a", "onset_state"] == 2 and t.loc["a", "onset_area_fraction"] == 0.05
    assert t.loc["b", "onset_state"] == 4 and t.loc["b", "onset_area_fraction"] == 0.25
    assert np.isnan(t.loc["c", "onset_state"]) and not t.loc["c", "false_alarm"]
    assert t.loc["d", "false_alarm"] and t.loc["d", "onset_state"] == 1
    assert onset_summary(t.reset_index()) == pytest.approx(
        {"area_median": 0.15, "before_10pct_fraction": 0.25, "missed_fraction": 0.25, "false_alarm_fraction": 0.25})
    with pytest.raises(ValueError, match="healthy recordings"):
        onset_threshold([])
