"""Post-hoc calibration of the detector's P(faulty), fitted on the validation split.

A boosting ensemble or a network trained with class-weighted losses ranks recordings well
but its P(faulty) is not a frequency: the weights move every probability towards the
minority class, and a flexible model is over-confident on units it has not seen. A
monotone map fitted afterwards on held-out rows fixes the probabilities without touching
the ranking (Niculescu-Mizil & Caruana 2005, "Predicting good probabilities with
supervised learning", ICML; Guo et al. 2017, "On calibration of modern neural networks").

Methods (``model.calibration``, :data:`CALIBRATIONS`):

- ``sigmoid`` (Platt 2000): P = 1 / (1 + exp(a s + b)) of the detector's score ``s`` (its
  log-odds where it has a ``decision_function``, else its P(faulty)), two parameters fitted
  by maximum likelihood with Platt's smoothed targets. Strictly monotone, so the ranking
  (AUROC) is exactly kept, and two parameters are well determined by the one to three
  hundred validation recordings a design has. The default: scikit-learn's guide and
  Niculescu-Mizil & Caruana both find isotonic regression over-fits below about a
  thousand calibration samples, where the sigmoid does as well or better.
- ``isotonic``: the non-decreasing step function of the score with the least squared
  error (pool-adjacent-violators), in its *centred* form (centred isotonic regression,
  Oron & Flournoy 2017, "Centered isotonic regression: point and interval estimation for
  dose-response studies", Statistics in Biopharmaceutical Research 9(3)): each pooled block
  becomes one knot at the middle of its score range with the block's fraction faulty, and
  the map interpolates linearly between knots. No shape assumed, but it needs more rows.
  Plain PAV steps are flat over each block and tie recordings the raw score told apart
  (on the fleet's 2,160 test recordings AUROC 0.852 against 0.862 with the sigmoid); the
  centred map rises strictly between the first and the last knot, so ties are left only
  below the first and above the last one.
- ``none``: the raw P(faulty).
- ``auto`` (a setting, not a map: :data:`CALIBRATION_SETTINGS`): the one of the three whose
  out-of-fold Brier score on the validation units is lowest (:func:`choose_calibration`:
  folds of whole units, each method fitted on the other folds and scored on the held-out
  one; ties go to the simpler map, none < sigmoid < isotonic), then fitted on every
  validation row. The sample-size rule above is a rule of thumb; with a thousand or more
  validation recordings (the fleet) the data can say which map calibrates new units better,
  without looking at the test units. The Brier score, not the ECE, chooses: it is a proper
  scoring rule (its expectation is lowest for the true probabilities), while the binned ECE
  is not, and between samples of a thousand or so it scatters by about its own size (a
  fitted map can score below the true probabilities). The card records the map chosen; the
  run logs both out-of-fold scores of each candidate.

Both are scikit-learn's :class:`~sklearn.calibration.CalibratedClassifierCV` around a
:class:`~sklearn.frozen.FrozenEstimator` (the fitted detector is never refitted) and fit
on the validation split only: the training rows' probabilities are over-fitted, and the
test rows are the unbiased estimate of the calibration the model card promises. Rows are
weighted by ``1 / windows of their recording`` so each validation recording counts once, as
it does in the per-recording metrics (:mod:`gearml.models.metrics`). A map fitted on
windows calibrates window probabilities; a recording's P(faulty) (the mean over its
windows) is then calibrated exactly when a recording is one window (``features.window_s:
null``, the default) and approximately otherwise.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy.special import expit
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.calibration import CalibratedClassifierCV
from sklearn.frozen import FrozenEstimator
from sklearn.isotonic import IsotonicRegression
from sklearn.model_selection import GroupKFold

from gearml.models.card import CALIBRATIONS
from gearml.models.metrics import expected_calibration_error

__all__ = ["CALIBRATIONS", "CALIBRATION_SETTINGS", "CalibrationChoice", "LogitScore", "ScoreMap",
           "calibrated_classifier", "centred_isotonic", "choose_calibration", "recording_weights", "resolve_calibration",
           "score_map"]

#: what ``model.calibration`` may say: one of the maps, or ``auto`` (chosen on the validation units)
CALIBRATION_SETTINGS = (*CALIBRATIONS, "auto")
#: folds of whole validation units for ``auto`` (fewer when there are fewer units)
AUTO_FOLDS = 5


def recording_weights(recording_id) -> np.ndarray:
    """``1 / n`` for each of the ``n`` windows of a recording: every recording weighs 1."""
    rid = pd.Series(np.asarray(recording_id))
    return 1.0 / rid.map(rid.value_counts()).to_numpy(dtype=float)


def calibrated_classifier(estimator, X, y, method: str, sample_weight=None) -> CalibratedClassifierCV:
    """The fitted binary ``estimator`` with a ``method`` calibration of its P(class 1) fitted
    on ``(X, y)`` (the validation rows): a scikit-learn classifier whose ``predict_proba``
    is calibrated. ``method``: ``"sigmoid"`` or ``"isotonic"``. A ValueError naming
    ``model.calibration`` when ``y`` lacks a class."""
    if method not in CALIBRATIONS or method == "none":
        raise ValueError(f"model.calibration = {method!r}: a calibration to fit is one of "
                         f"{[m for m in CALIBRATIONS if m != 'none']}")
    y = np.asarray(y).astype(int)
    counts = np.bincount(y, minlength=2)
    if len(counts) != 2 or counts.min() < 1:
        raise ValueError(f"model.calibration = {method!r}: the validation split has {counts[0]} "
                         f"healthy and {counts[-1] if len(counts) > 1 else 0} faulty windows; a "
                         "calibration needs both (set model.calibration=none or give the split both classes)")
    # one "fold" holding every row: with a frozen estimator nothing is refitted, the
    # calibrator is fitted once on the estimator's scores of all the rows (ensemble='auto'
    # is False for a FrozenEstimator), and a class needs no more than one row (k-fold
    # splits would need k of each)
    rows = np.arange(len(y))
    cal = CalibratedClassifierCV(FrozenEstimator(estimator), method=method, cv=[(rows, rows)])
    with warnings.catch_warnings():
        # the weights are meant for the calibrator only: the frozen estimator is not refitted
        warnings.filterwarnings("ignore", message=".*sample weights will only be used for the calibration")
        cal.fit(X, y, sample_weight=sample_weight)
    if method == "isotonic":
        for fitted in cal.calibrated_classifiers_:
            fitted.calibrators = [centred_isotonic(c) for c in fitted.calibrators]
    return cal


def centred_isotonic(iso: IsotonicRegression) -> IsotonicRegression:
    """The centred form of a fitted isotonic regression (module docstring): one knot per
    pooled block, at the middle of the block's kept end points (scikit-learn keeps the
    first and the last score of each constant block), with the block's value; the knots'
    values rise strictly, so an isotonic fit through them is the piecewise-linear map
    through them (clipped outside, as ``iso``)."""
    x, v = np.asarray(iso.X_thresholds_, float), np.asarray(iso.y_thresholds_, float)
    start = np.r_[True, v[1:] != v[:-1]]                 # the first knot of each block
    block = np.cumsum(start) - 1
    centres = np.bincount(block, weights=x) / np.bincount(block)
    return IsotonicRegression(y_min=iso.y_min, y_max=iso.y_max, increasing=True,
                              out_of_bounds="clip").fit(centres, v[start])


@dataclass(frozen=True)
class CalibrationChoice:
    """Which calibration map a detector carries and why: ``method`` (one of
    :data:`CALIBRATIONS`), ``setting`` (the ``model.calibration`` it came from: the method
    itself, or ``auto``) and, for ``auto``, ``cv_brier`` (what chose: the out-of-fold
    per-recording Brier score of each candidate on the validation units, NaN where a fold
    lacked a class) and ``cv_ece`` (the same predictions' ECE) over ``n_folds`` folds of
    whole units."""

    method: str
    setting: str
    cv_brier: dict[str, float] = field(default_factory=dict)
    cv_ece: dict[str, float] = field(default_factory=dict)
    n_folds: int = 0


def _take(X, idx):
    """Rows ``idx`` of a DataFrame or an array."""
    return X.iloc[idx] if hasattr(X, "iloc") else np.asarray(X)[idx]


def _recording_scores(y, p, recording_id) -> tuple[float, float]:
    """``(Brier score, ECE)`` over recordings (the mean P(faulty) of each recording's
    windows, as the run scores them)."""
    df = pd.DataFrame({"r": np.asarray(recording_id), "y": np.asarray(y, int), "p": np.asarray(p, float)})
    g = df.groupby("r", sort=False).agg(y=("y", "max"), p=("p", "mean"))
    return float(np.mean((g.p - g.y) ** 2)), expected_calibration_error(g.y.to_numpy(), g.p.to_numpy())


def choose_calibration(estimator, X, y, groups, recording_id, sample_weight=None,
                       candidates=CALIBRATIONS, n_folds: int = AUTO_FOLDS) -> CalibrationChoice:
    """The calibration map of :data:`CALIBRATIONS` whose out-of-fold Brier score on ``(X, y)``
    (the validation rows) is lowest. The rows are dealt into ``min(n_folds, units)`` folds of whole
    ``groups`` (units: a map is judged on units it was not fitted on, as the test units will
    judge it); each candidate is fitted by :func:`calibrated_classifier` on the other folds
    (``none``: the raw ``predict_proba``) and predicts the held-out fold; the pooled
    out-of-fold probabilities are scored per recording (``recording_id``; the ECE of the
    same probabilities is kept beside it). A candidate that
    cannot be fitted on some fold (a class missing there) scores NaN and is not chosen; ties
    go to the earlier candidate (the simpler map). Raises ValueError for fewer than 2 groups."""
    y = np.asarray(y).astype(int)
    groups = np.asarray(groups)
    n_groups = len(np.unique(groups))
    if n_groups < 2:
        raise ValueError(f"model.calibration = 'auto': the validation split has {n_groups} unit(s); "
                         "choosing a map out of fold needs at least 2 (set model.calibration to a map)")
    w = None if sample_weight is None else np.asarray(sample_weight, float)
    folds = list(GroupKFold(n_splits=min(n_folds, n_groups)).split(np.zeros(len(y)), y, groups))
    brier, ece = {}, {}
    for m in candidates:
        p = np.full(len(y), np.nan)
        for tr, te in folds:
            if m == "none":
                p[te] = estimator.predict_proba(_take(X, te))[:, 1]
                continue
            if np.unique(y[tr]).size < 2:
                break
            cal = calibrated_classifier(estimator, _take(X, tr), y[tr], m, None if w is None else w[tr])
            p[te] = cal.predict_proba(_take(X, te))[:, 1]
        brier[m], ece[m] = (_recording_scores(y, p, recording_id) if np.isfinite(p).all()
                            else (float("nan"), float("nan")))
    finite = [m for m in candidates if np.isfinite(brier[m])]
    best = min(finite, key=lambda m: (brier[m], candidates.index(m)))
    return CalibrationChoice(best, "auto", brier, ece, len(folds))


def resolve_calibration(setting: str, estimator, X, y, rows: pd.DataFrame, sample_weight=None) -> CalibrationChoice:
    """The map a ``model.calibration`` setting stands for on these validation rows: the
    setting itself, or for ``auto`` :func:`choose_calibration` with the rows' units as folds
    (``unit_id``; designs without units: each recording its own group)."""
    if setting not in CALIBRATION_SETTINGS:
        raise ValueError(f"model.calibration = {setting!r}: must be one of {list(CALIBRATION_SETTINGS)}")
    if setting != "auto":
        return CalibrationChoice(setting, setting)
    groups = rows["unit_id"] if "unit_id" in rows else rows["recording_id"]
    return choose_calibration(estimator, X, y, groups.to_numpy(), rows["recording_id"].to_numpy(), sample_weight)


class LogitScore(ClassifierMixin, BaseEstimator):
    """A binary "classifier" whose input already is its score: column 0 of ``X`` is the
    log-odds of class 1 (e.g. a network's detection logit difference). It lets a score
    computed elsewhere be calibrated by :func:`calibrated_classifier` exactly as a
    scikit-learn detector is, with the same fitting code."""

    def fit(self, X, y):
        self.classes_ = np.unique(np.asarray(y).astype(int))
        return self

    def decision_function(self, X) -> np.ndarray:
        return np.asarray(X, dtype=float)[:, 0]

    def predict_proba(self, X) -> np.ndarray:
        p = expit(self.decision_function(X))
        return np.column_stack([1.0 - p, p])

    def predict(self, X) -> np.ndarray:
        return (self.decision_function(X) > 0).astype(int)


@dataclass(frozen=True)
class ScoreMap:
    """A fitted calibration as numbers, for a model that applies it itself (the CNN's
    torch module): P(class 1) of a score ``s``.

    ``sigmoid``: ``1 / (1 + exp(a s + b))`` (scikit-learn's sign convention: ``a < 0`` for
    a score that rises with class 1). ``isotonic``: ``s`` interpolated linearly in the
    knots ``(x, y)``, clipped to ``y[0]`` / ``y[-1]`` outside them. ``none``: the logistic
    of ``s`` (the score is a log-odds).
    """

    method: str
    a: float = 0.0
    b: float = 0.0
    x: tuple[float, ...] = ()
    y: tuple[float, ...] = ()

    def __post_init__(self):
        if self.method not in CALIBRATIONS:
            raise ValueError(f"model.calibration = {self.method!r}: must be one of {list(CALIBRATIONS)}")
        if self.method == "isotonic" and (len(self.x) != len(self.y) or not self.x):
            raise ValueError(f"isotonic calibration: {len(self.x)} knots x and {len(self.y)} values y; "
                             "needs the same non-zero number")

    def __call__(self, s) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        if self.method == "sigmoid":
            return expit(-(self.a * s + self.b))
        if self.method == "isotonic":
            return np.interp(s, self.x, self.y)
        return expit(s)


def score_map(cal: CalibratedClassifierCV) -> ScoreMap:
    """The :class:`ScoreMap` of a binary :func:`calibrated_classifier` (its one fitted
    calibrator: ``ensemble`` is False for a frozen estimator)."""
    (fitted,) = cal.calibrated_classifiers_
    (c,) = fitted.calibrators
    if cal.method == "sigmoid":
        return ScoreMap("sigmoid", a=float(c.a_), b=float(c.b_))
    if cal.method == "isotonic":
        return ScoreMap("isotonic", x=tuple(map(float, c.X_thresholds_)), y=tuple(map(float, c.y_thresholds_)))
    raise ValueError(f"model.calibration = {cal.method!r}: not a calibration gearml carries")
