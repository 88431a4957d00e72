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
