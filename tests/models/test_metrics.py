import pytest

from gearml.models.metrics import confusion_counts, detection_metrics


def test_confusion_counts_at_the_threshold():
    y = [0, 0, 0, 1, 1]
    p = [0.1, 0.6, 0.5, 0.49, 0.9]          # 0.5 counts as faulty, as in detection_metrics
    assert confusion_counts(y, p) == {"tn": 1, "fp": 2, "fn": 1, "tp": 1}
    assert confusion_counts(y, p, threshold=0.95) == {"tn": 3, "fp": 0, "fn": 2, "tp": 0}
    c = confusion_counts(y, p)
    bal = 0.5 * (c["tp"] / (c["tp"] + c["fn"]) + c["tn"] / (c["tn"] + c["fp"]))
    assert detection_metrics(y, p)["balanced_accuracy"] == pytest.approx(bal)


def test_ece_of_calibrated_and_overconfident_probabilities():
    """Closed forms: outcomes drawn with the stated probability give ECE -> 0; a forecaster
    that says 0.9 for events that happen half the time has ECE 0.4; one bin per value."""
    import numpy as np
    from gearml.models.metrics import expected_calibration_error, reliability_table
    rng = np.random.default_rng(0)
    p = rng.uniform(size=200_000)
    y = rng.uniform(size=p.size) < p
    assert expected_calibration_error(y, p) < 0.01
    y2 = rng.uniform(size=100_000) < 0.5
    assert abs(expected_calibration_error(y2, np.full(y2.size, 0.9)) - 0.4) < 0.01
    t = reliability_table([0, 1, 1, 0], [0.05, 0.95, 0.55, 0.45])
    assert list(t.bin) == [0, 4, 5, 9] and list(t.n) == [1, 1, 1, 1]
    assert expected_calibration_error([0, 1, 1, 0], [0.05, 0.95, 0.55, 0.45]) == pytest.approx((0.05 + 0.05 + 0.45 + 0.45) / 4)
    assert np.isnan(expected_calibration_error([], []))
