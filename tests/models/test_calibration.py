"""gearml.models.calibration and the families' calibrate(): a deliberately miscalibrated
score with a known true probability, the ranking kept, the validation rows only, and the
logged detector carrying the calibration."""

import numpy as np
import pandas as pd
import pytest
import torch
from sklearn.metrics import roc_auc_score

from gearml.models.boosting import BoostingConfig, BoostingFamily
from gearml.models.calibration import (LogitScore, ScoreMap, calibrated_classifier, centred_isotonic, choose_calibration,
                                      recording_weights, resolve_calibration, score_map)
from gearml.models.cnn import CNNConfig, CNNFamily, DetectCalibration
from gearml.models.evaluation import task_labels
from gearml.models.family import Split
from gearml.models.metrics import expected_calibration_error

TEMPERATURE = 3.0   # the score is 3x too confident: true P = sigmoid(z / 3), claimed sigmoid(z)


def _overconfident(n, seed):
    """Scores z ~ N(0, 3^2) whose claimed P(faulty) = sigmoid(z) but whose labels are
    drawn from the true P = sigmoid(z / TEMPERATURE) (a logistic with the wrong temperature)."""
    rng = np.random.default_rng(seed)
    z = rng.normal(0.0, 3.0, n)
    p_true = 1.0 / (1.0 + np.exp(-z / TEMPERATURE))
    return z, (rng.random(n) < p_true).astype(int), p_true


def _fit(method, n=4000, seed=0):
    z, y, _ = _overconfident(n, seed)
    return calibrated_classifier(LogitScore().fit(z[:, None], y), z[:, None], y, method)


@pytest.mark.parametrize("method", ["sigmoid", "isotonic"])
def test_calibration_removes_a_wrong_temperature_and_keeps_the_ranking(method):
    cal = _fit(method)
    z, y, p_true = _overconfident(4000, seed=1)          # new rows: a held-out check
    raw = 1.0 / (1.0 + np.exp(-z))
    p = cal.predict_proba(z[:, None])[:, 1]
    ece_raw, ece = expected_calibration_error(y, raw), expected_calibration_error(y, p)
    # the sampling floor: the true probabilities' own ECE on these 4000 labels (about 0.02)
    floor = expected_calibration_error(y, p_true)
    # the claimed probabilities are far off (ECE about 0.16 for this temperature) ...
    assert ece_raw > floor + 0.1
    # ... the calibrated ones at the floor
    assert ece < floor + 0.01
    # and close to the closed-form true probability everywhere, not only on average
    assert np.mean(np.abs(p - p_true)) < (0.01 if method == "sigmoid" else 0.03)
    auc_raw, auc = roc_auc_score(y, raw), roc_auc_score(y, p)
    if method == "sigmoid":    # strictly monotone: the ranking is the score's, exactly
        assert auc == auc_raw
    else:                      # non-decreasing steps: ties can only cost a little
        assert abs(auc - auc_raw) < 0.005


def test_centred_isotonic_puts_one_knot_mid_block_and_rises_strictly_between_knots():
    """Oron & Flournoy's centring of a PAV fit: the same block values, one knot at the
    middle of each block's score range, strictly rising between the first and last knot
    (so no recordings are tied there), clipped outside; a single block stays constant."""
    from sklearn.isotonic import IsotonicRegression
    z, y, _ = _overconfident(600, seed=2)
    iso = IsotonicRegression(y_min=0.0, y_max=1.0, out_of_bounds="clip").fit(z, y)
    c = centred_isotonic(iso)
    values = np.unique(iso.y_thresholds_)
    np.testing.assert_array_equal(c.y_thresholds_, values)
    assert np.all(np.diff(c.X_thresholds_) > 0) and np.all(np.diff(c.y_thresholds_) > 0)
    for xc, v in zip(c.X_thresholds_, values):       # each knot inside its own block
        block = iso.X_thresholds_[iso.y_thresholds_ == v]
        assert block.min() <= xc <= block.max() and xc == pytest.approx((block.min() + block.max()) / 2)
    s = np.sort(np.random.default_rng(0).uniform(c.X_thresholds_[0], c.X_thresholds_[-1], 500))
    assert np.all(np.diff(c.predict(s)) > 0)
    assert len(np.unique(iso.predict(s))) < 0.2 * s.size       # the plain steps tie most of them
    np.testing.assert_allclose(c.predict([z.min() - 5, z.max() + 5]), [values[0], values[-1]])
    one = centred_isotonic(IsotonicRegression(out_of_bounds="clip").fit([0.0, 1.0, 2.0], [0.4, 0.4, 0.4]))
    np.testing.assert_allclose(one.predict([-1.0, 1.0, 5.0]), 0.4)
    # the family's isotonic map is the centred one
    m = score_map(_fit("isotonic", n=600, seed=2))
    np.testing.assert_allclose(m.x, c.X_thresholds_)
    np.testing.assert_allclose(m.y, c.y_thresholds_)


def test_sigmoid_finds_the_inverse_temperature():
    """Platt's fit of P = 1 / (1 + exp(a z + b)) to labels drawn with sigmoid(z / 3): a = -1/3, b = 0."""
    m = score_map(_fit("sigmoid", n=20000))
    assert m.method == "sigmoid"
    assert m.a == pytest.approx(-1.0 / TEMPERATURE, abs=0.02) and m.b == pytest.approx(0.0, abs=0.05)


@pytest.mark.parametrize("method", ["sigmoid", "isotonic"])
def test_the_score_map_and_its_torch_module_are_the_fitted_calibrator(method):
    """What the CNN carries (ScoreMap -> DetectCalibration in torch) is scikit-learn's fit."""
    cal = _fit(method, n=500)
    s = np.linspace(-15, 15, 301)                       # beyond the knots on both sides
    ref = cal.predict_proba(s[:, None])[:, 1]
    m = score_map(cal)
    np.testing.assert_allclose(m(s), ref, atol=1e-12)
    det = torch.tensor(np.column_stack([np.full_like(s, 0.7), s + 0.7]), dtype=torch.float32)  # z = s
    np.testing.assert_allclose(DetectCalibration(m)(det).numpy(), ref, atol=1e-5)


def test_no_calibration_is_the_softmax():
    det = torch.tensor([[0.0, 2.0], [1.0, -1.0], [3.0, 3.0]])
    torch.testing.assert_close(DetectCalibration(ScoreMap("none"))(det), torch.softmax(det, -1)[:, 1])
    np.testing.assert_allclose(ScoreMap("none")([0.0, np.log(3.0)]), [0.5, 0.75])


def test_recordings_weigh_one_each():
    np.testing.assert_allclose(recording_weights(["a", "a", "b", "c", "c", "c"]),
                               [0.5, 0.5, 1.0, 1 / 3, 1 / 3, 1 / 3])


def test_a_missing_class_and_unknown_methods_name_the_setting():
    z = np.array([[0.1], [0.2], [0.3], [0.4]])
    with pytest.raises(ValueError, match=r"model\.calibration = 'sigmoid': the validation split has 4 "
                                         r"healthy and 0 faulty"):
        calibrated_classifier(LogitScore().fit(z, [0, 1]), z, [0, 0, 0, 0], "sigmoid")
    # one of each is enough to fit (Platt's smoothed targets keep two rows sane)
    m = score_map(calibrated_classifier(LogitScore().fit(z[:2], [0, 1]), z[:2], [0, 1], "sigmoid"))
    assert 0.0 < m(0.1) < m(0.2) < 1.0
    with pytest.raises(ValueError, match=r"model\.calibration = 'beta'"):
        calibrated_classifier(LogitScore().fit(z, [0, 1]), z, [0, 0, 1, 1], "beta")
    with pytest.raises(ValueError, match=r"model\.calibration = 'platt'"):
        ScoreMap("platt")


# --- auto: the map chosen out of fold on the validation units -------------------------

def _units(z, y, per_unit=40):
    """Rows in units of ``per_unit`` recordings (one row each)."""
    n = len(z)
    return pd.DataFrame({"unit_id": np.arange(n) // per_unit, "recording_id": [f"r{i}" for i in range(n)]})


def _choose(z, y, **kw):
    rows = _units(z, y)
    return choose_calibration(LogitScore().fit(z[:, None], y), z[:, None], y, rows.unit_id, rows.recording_id, **kw)


def test_auto_keeps_a_calibrated_score_and_fixes_a_wrong_temperature():
    """Labels drawn from sigmoid(z): the raw probability is right, so whichever map is chosen
    calibrates new rows to the sampling floor (the true probabilities' own ECE); from
    sigmoid(z / 3): the raw one is far off (ECE about 0.16) and a map is chosen that brings
    it near the floor (with 3000 rows the isotonic steps score as well as the sigmoid)."""
    rng = np.random.default_rng(3)
    z = rng.normal(0.0, 3.0, 3000)
    right = (rng.random(z.size) < 1.0 / (1.0 + np.exp(-z))).astype(int)
    c = _choose(z, right)
    assert c.setting == "auto" and c.n_folds == 5
    assert set(c.cv_brier) == set(c.cv_ece) == {"none", "sigmoid", "isotonic"}
    assert c.cv_brier[c.method] == min(c.cv_brier.values())
    zn = rng.normal(0.0, 3.0, 4000)
    p_true = 1.0 / (1.0 + np.exp(-zn))
    yn = (rng.random(zn.size) < p_true).astype(int)
    p = (p_true if c.method == "none" else calibrated_classifier(
        LogitScore().fit(z[:, None], right), z[:, None], right, c.method).predict_proba(zn[:, None])[:, 1])
    assert expected_calibration_error(yn, p) < expected_calibration_error(yn, p_true) + 0.01
    z3, y3, _ = _overconfident(3000, seed=4)
    c3 = _choose(z3, y3)
    assert c3.cv_ece["none"] > 0.1 and c3.method != "none"
    assert c3.cv_ece["sigmoid"] < 0.04 and c3.cv_ece[c3.method] < 0.04


def test_auto_takes_isotonic_where_the_true_map_is_no_sigmoid():
    """A step: P(faulty) = 0.1 below z = 0 and 0.9 above, whatever |z| -- no logistic of z
    fits it, the isotonic steps do (with enough rows)."""
    rng = np.random.default_rng(5)
    z = rng.normal(0.0, 3.0, 4000)
    y = (rng.random(z.size) < np.where(z > 0, 0.9, 0.1)).astype(int)
    c = _choose(z, y)
    assert c.method == "isotonic" and c.cv_ece["isotonic"] < c.cv_ece["sigmoid"] - 0.02
    assert c.cv_brier["isotonic"] < c.cv_brier["sigmoid"]


def test_auto_folds_hold_whole_units():
    """No unit's rows are both fitted on and scored: a map that memorised a unit would win
    otherwise. Spy on the rows each fold's calibrator is fitted on."""
    rng = np.random.default_rng(6)
    z = rng.normal(0.0, 2.0, 400)
    y = (rng.random(z.size) < 1.0 / (1.0 + np.exp(-z))).astype(int)
    rows = _units(z, y, per_unit=40)
    seen = []

    class Spy(LogitScore):
        def predict_proba(self, X):
            seen.append(np.asarray(X)[:, 0].copy())
            return super().predict_proba(X)

    choose_calibration(Spy().fit(z[:, None], y), z[:, None], y, rows.unit_id, rows.recording_id,
                       candidates=("none",))
    unit_of = dict(zip(z, rows.unit_id))
    held_out = [set(unit_of[v] for v in part) for part in seen]
    assert len(held_out) == 5 and sum(len(h) for h in held_out) == 10
    assert all(not (a & b) for i, a in enumerate(held_out) for b in held_out[i + 1:])


def test_auto_needs_two_units_and_a_plain_setting_is_itself():
    z = np.linspace(-2, 2, 20)[:, None]
    y = np.tile([0, 1], 10)
    one = pd.DataFrame({"unit_id": np.zeros(20, int), "recording_id": [f"r{i}" for i in range(20)]})
    with pytest.raises(ValueError, match=r"model\.calibration = 'auto': the validation split has 1 unit"):
        resolve_calibration("auto", LogitScore().fit(z, y), z, y, one)
    c = resolve_calibration("sigmoid", LogitScore().fit(z, y), z, y, one)
    assert (c.method, c.setting, c.cv_brier, c.cv_ece) == ("sigmoid", "sigmoid", {}, {})
    with pytest.raises(ValueError, match=r"model\.calibration = 'beta'"):
        resolve_calibration("beta", LogitScore().fit(z, y), z, y, one)


# --- the families -------------------------------------------------------------------

def _rows(n, rng, shift=1.0):
    """Windows of n/2 recordings (2 each): faulty ones have a larger RMS, overlapping the
    healthy ones (so the probabilities are not all 0 or 1)."""
    faulty = np.repeat(np.arange(n // 2) % 2 == 1, 2)
    return pd.DataFrame({
        "recording_id": np.repeat([f"r{i}" for i in range(n // 2)], 2), "window": np.tile([0, 1], n // 2),
        "fault_type": np.where(faulty, "pitting", "healthy"), "grade": np.where(faulty, 3, 0),
        "grade_name": np.where(faulty, "severe", "healthy"), "pitted_area_fraction": np.where(faulty, 0.2, 0.0),
        "time_rms": rng.normal(1.0, 0.6, n) + shift * faulty, "time_kurtosis": rng.normal(3.0, 0.1, n)})


def _split(rows, images=None):
    return Split(rows, rows if images is None else images, task_labels(rows, [0, 3]))


def _boosting_splits(seed=0):
    rng = np.random.default_rng(seed)
    return [_split(_rows(n, rng)) for n in (200, 120, 60)]


def test_boosting_calibration_sees_the_validation_rows_only():
    """The fitted calibration is a function of the validation rows: the test rows, their
    labels or features, change nothing; other validation rows change it."""
    train, val, test = _boosting_splits()
    fam = BoostingFamily(BoostingConfig(n_estimators=20), seed=0, n_jobs=1).fit(train, val, 2)
    fam.calibrate(val, "sigmoid")
    probe = _rows(40, np.random.default_rng(7))
    p = fam.predict(probe).p_faulty
    # predicting (or scoring) any test set leaves it as it was
    fam.predict(test.inputs)
    flipped = test.rows.assign(fault_type=np.where(test.rows.fault_type == "healthy", "pitting", "healthy"))
    fam.predict(_split(flipped).inputs)
    np.testing.assert_array_equal(fam.predict(probe).p_faulty, p)
    # refitted on the same validation rows: the same map (deterministic, no test input)
    again = BoostingFamily(BoostingConfig(n_estimators=20), seed=0, n_jobs=1).fit(train, val, 2)
    np.testing.assert_array_equal(again.calibrate(val, "sigmoid").predict(probe).p_faulty, p)
    # other validation rows: another map
    other = _split(_rows(120, np.random.default_rng(99)))
    assert not np.array_equal(again.calibrate(other, "sigmoid").predict(probe).p_faulty, p)


def test_boosting_calibrate_none_restores_the_raw_detector():
    train, val, test = _boosting_splits()
    fam = BoostingFamily(BoostingConfig(n_estimators=20), seed=0, n_jobs=1).fit(train, val, 2)
    raw = fam.predict(test.inputs).p_faulty
    cal = fam.calibrate(val, "isotonic").predict(test.inputs).p_faulty
    assert not np.allclose(cal, raw)
    np.testing.assert_array_equal(fam.calibrate(val, "none").predict(test.inputs).p_faulty, raw)
    np.testing.assert_array_equal(fam.detector_.predict_proba(test.inputs[fam.columns_])[:, 1], raw)


def _in_a_run(tmp_path, log):
    import mlflow
    from gearml.tracking.conventions import use_tracking_uri
    # not mlflow.set_tracking_uri: MLflow 3 exports $MLFLOW_TRACKING_URI with it, and later
    # tests in this worker would log into this store
    use_tracking_uri(f"sqlite:///{tmp_path}/mlflow.db")
    mlflow.set_experiment("calibration-test")
    with mlflow.start_run():
        return log()


@pytest.mark.parametrize("method", ["sigmoid", "isotonic"])
def test_a_logged_boosting_detector_returns_the_calibrated_probability(tmp_path, method):
    import mlflow
    train, val, test = _boosting_splits()
    fam = BoostingFamily(BoostingConfig(n_estimators=20), seed=0, n_jobs=1).fit(train, val, 2).calibrate(val, method)
    card = tmp_path / "feature_config.json"
    card.write_text("{}")
    infos = _in_a_run(tmp_path, lambda: fam.log_models(test.inputs, {"detect": [str(card)], "grade": [str(card)]}))
    loaded = mlflow.pyfunc.load_model(infos["detect"].model_uri)     # skops: the trusted types suffice
    cols = [c.name for c in loaded.metadata.get_input_schema().inputs]
    out = np.asarray(loaded.predict(test.inputs[cols]))
    np.testing.assert_allclose(out[:, 1], fam.predict(test.inputs).p_faulty, rtol=1e-12)
    assert not np.allclose(out[:, 1], fam.detector_.predict_proba(test.inputs[fam.columns_])[:, 1])


def _cnn_splits(seed=0):
    rng = np.random.default_rng(seed)
    out = []
    for n in (64, 48, 24):
        rows = _rows(n, rng, shift=2.0)
        scale = rows.time_rms.to_numpy(np.float32).clip(0.1)[:, None, None, None]
        out.append(_split(rows, scale * rng.standard_normal((n, 1, 8, 8)).astype(np.float32)))
    return out


@pytest.mark.parametrize("method", ["sigmoid", "isotonic"])
def test_a_logged_cnn_detector_returns_the_calibrated_probability_on_the_cpu(tmp_path, method):
    """The exported (pt2) detector carries the calibration: loaded by MLflow it gives what
    the family predicts, which is not the raw softmax."""
    import mlflow
    train, val, test = _cnn_splits()
    fam = CNNFamily(CNNConfig(channels=(4, 8), epochs=3, batch_size=16, num_threads=1, standardize=False), seed=0)
    fam.fit(train, val, 2)
    raw = fam.predict(test.inputs).p_faulty
    fam.calibrate(val, method)
    p = fam.predict(test.inputs).p_faulty
    assert not np.allclose(p, raw, atol=1e-3)
    if method == "sigmoid":    # strictly monotone: the same ranking
        assert roc_auc_score(test.labels.detect, p) == pytest.approx(roc_auc_score(test.labels.detect, raw), abs=1e-6)
    card = tmp_path / "feature_config.json"
    card.write_text("{}")
    infos = _in_a_run(tmp_path, lambda: fam.log_models(test.inputs, {"detect": [str(card)], "grade": [str(card)]}))
    loaded = mlflow.pyfunc.load_model(infos["detect"].model_uri, model_config={"device": "cpu"})
    out = np.asarray(loaded.predict(np.ascontiguousarray(test.inputs)))
    np.testing.assert_allclose(out[:, 1], p, atol=1e-5)
    np.testing.assert_allclose(out.sum(1), 1.0, atol=1e-6)
    # the grader is untouched by the detector's calibration
    grader = mlflow.pyfunc.load_model(infos["grade"].model_uri, model_config={"device": "cpu"})
    np.testing.assert_allclose(np.asarray(grader.predict(np.ascontiguousarray(test.inputs))),
                               fam.predict(test.inputs).grade_proba, atol=1e-5)


@pytest.mark.parametrize("family", ["boosting", "cnn"])
def test_auto_in_a_family_fits_the_map_it_chose(family):
    """calibrate(val, 'auto') resolves to one map (calibration_choice_) and the family then
    predicts exactly what calibrating with that map directly gives."""
    if family == "boosting":
        train, val, test = _boosting_splits()
        make = lambda: BoostingFamily(BoostingConfig(n_estimators=20), seed=0, n_jobs=1).fit(train, val, 2)
    else:
        train, val, test = _cnn_splits()
        cfg = CNNConfig(channels=(4, 8), epochs=3, batch_size=16, num_threads=1, standardize=False)
        make = lambda: CNNFamily(cfg, seed=0).fit(train, val, 2)
    fam = make().calibrate(val, "auto")
    c = fam.calibration_choice_
    assert c.setting == "auto" and c.method in ("none", "sigmoid", "isotonic") and c.n_folds >= 2
    direct = make().calibrate(val, c.method)
    assert direct.calibration_choice_.setting == c.method and not direct.calibration_choice_.cv_brier
    np.testing.assert_allclose(fam.predict(test.inputs).p_faulty, direct.predict(test.inputs).p_faulty, atol=1e-6)
