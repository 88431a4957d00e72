"""gearml.models.boosting: every kind builds, learns a small separable problem, and
reproduces itself for a seed."""

import numpy as np
import pandas as pd
import pytest
from sklearn.metrics import accuracy_score, r2_score

from gearml.models.boosting import BOOSTING_KINDS, make_classifier, make_regressor

SMALL = {"n_estimators": 40, "learning_rate": 0.2, "max_leaf_nodes": 8, "n_jobs": 1}


def _problem(seed, n=240, n_classes=2):
    """Five features; the class is a band of feature 0 + feature 1 (not one threshold)."""
    rng = np.random.default_rng(seed)
    X = pd.DataFrame(rng.normal(size=(n, 5)), columns=[f"f{i}" for i in range(5)])
    s = X.f0 + X.f1
    y = np.digitize(s, np.quantile(s, np.linspace(0, 1, n_classes + 1)[1:-1]))
    area = 0.3 * X.f0 - 0.2 * X.f2 ** 2 + rng.normal(0, 0.02, n)
    return X, y, area


def test_kinds():
    assert BOOSTING_KINDS == ("hgb", "lightgbm", "xgboost")
    for make in (make_classifier, make_regressor):
        with pytest.raises(ValueError, match=r"model.kind = 'rf': choose one of \['hgb', 'lightgbm', 'xgboost'\]"):
            make("rf")


@pytest.mark.parametrize("kind", BOOSTING_KINDS)
def test_classifier_learns_better_than_chance_and_reproduces(kind):
    X, y, _ = _problem(0)
    X_test, y_test, _ = _problem(1)
    clf = make_classifier(kind, seed=3, **SMALL).fit(X, y)
    assert accuracy_score(y_test, clf.predict(X_test)) > 0.8          # chance: 0.5
    p = clf.predict_proba(X_test)
    assert p.shape == (len(X_test), 2) and np.allclose(p.sum(1), 1.0, atol=1e-6)
    again = make_classifier(kind, seed=3, **SMALL).fit(X, y)
    np.testing.assert_array_equal(again.predict_proba(X_test), p)
    # the caller balances classes with sample weights; every kind takes them
    w = np.where(y == 1, 3.0, 1.0)
    weighted = make_classifier(kind, seed=3, **SMALL).fit(X, y, sample_weight=w)
    assert weighted.predict_proba(X_test)[:, 1].mean() > p[:, 1].mean()
    # the grader: several ordinal grades
    X3, y3, _ = _problem(0, n=360, n_classes=3)
    X3t, y3t, _ = _problem(1, n=360, n_classes=3)
    g = make_classifier(kind, seed=3, **SMALL).fit(X3, y3)
    assert g.predict_proba(X3t).shape == (360, 3)
    assert accuracy_score(y3t, g.predict(X3t)) > 0.6                  # chance: 1/3


@pytest.mark.parametrize("kind", BOOSTING_KINDS)
def test_regressor_learns_the_area_and_reproduces(kind):
    X, _, area = _problem(0)
    X_test, _, area_test = _problem(1)
    reg = make_regressor(kind, seed=5, **SMALL).fit(X, area)
    pred = reg.predict(X_test)
    assert r2_score(area_test, pred) > 0.7
    np.testing.assert_array_equal(make_regressor(kind, seed=5, **SMALL).fit(X, area).predict(X_test), pred)


@pytest.mark.parametrize("kind", BOOSTING_KINDS)
def test_settings_reach_the_estimator(kind):
    for make in (make_classifier, make_regressor):
        p = make(kind, seed=7, n_estimators=11, learning_rate=0.3, max_depth=None, max_leaf_nodes=5,
                 n_jobs=1).get_params()
        assert p["random_state"] == 7 and p["learning_rate"] == 0.3
        if kind == "hgb":
            assert (p["max_iter"], p["max_depth"], p["max_leaf_nodes"], p["early_stopping"]) == (11, None, 5, False)
        elif kind == "lightgbm":
            assert (p["n_estimators"], p["max_depth"], p["num_leaves"], p["n_jobs"]) == (11, -1, 5, 1)
            assert p["deterministic"] is True
        else:
            assert (p["n_estimators"], p["max_depth"], p["max_leaves"], p["n_jobs"]) == (11, 6, 5, 1)
        assert make(kind, max_depth=3).get_params()["max_depth"] == 3


def _family_split(n, rng):
    from gearml.models.evaluation import task_labels
    from gearml.models.family import Split
    faulty = np.arange(n) % 2 == 1
    rows = pd.DataFrame({
        "recording_id": [f"r{i}" for i in range(n)], "window": 0,
        "fault_type": np.where(faulty, "pitting", "healthy"), "grade": np.where(faulty, 3, 0),
        "grade_name": np.where(faulty, "severe", "healthy"), "pitted_area_fraction": np.where(faulty, 0.2, 0.0),
        "rel_mf_z_max": rng.normal(0.0, 1.0, n) + 2.0 * faulty, "tsa_rms": rng.normal(1.0, 0.2, n),
        "time_kurtosis": rng.normal(3.0, 0.1, n)})
    return Split(rows, rows, task_labels(rows, [0, 3]))


def test_the_detector_can_have_its_own_columns():
    """model.detector_columns: the detector sees only the columns with those prefixes (and
    predicts from them), the grader and area regressor every model column; from the config
    dict too; prefixes that match no model column are refused, naming the key."""
    from gearml.models.boosting import BoostingConfig, BoostingFamily
    rng = np.random.default_rng(0)
    train, val = _family_split(200, rng), _family_split(80, rng)
    fam = BoostingFamily.from_config({"kind": "hgb", "n_estimators": 20, "learning_rate": 0.1, "max_depth": None,
                                      "max_leaf_nodes": 8, "columns": None, "detector_columns": ["rel_mf_"]},
                                     seed=0, num_threads=1).fit(train, val, 2)
    assert fam.detector_columns_ == ["rel_mf_z_max"] and list(fam.detector_.feature_names_in_) == ["rel_mf_z_max"]
    assert set(fam.grader_.feature_names_in_) == {"rel_mf_z_max", "tsa_rms", "time_kurtosis"}
    p = fam.calibrate(val, "none").predict(val.inputs).p_faulty
    np.testing.assert_array_equal(p, fam.detector_.predict_proba(val.inputs[["rel_mf_z_max"]])[:, 1])
    with pytest.raises(ValueError, match=r"model.detector_columns = \['wheel_'\]: none of the model's columns"):
        BoostingFamily(BoostingConfig(n_estimators=5, detector_columns=("wheel_",)), n_jobs=1).fit(train, val, 2)
    with pytest.raises(ValueError, match=r"model.detector_columns = \[\]: must be a non-empty list"):
        BoostingConfig(detector_columns=())
