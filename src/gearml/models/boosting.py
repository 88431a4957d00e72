"""Gradient boosting on the scalar feature table: one estimator per task.

``kind`` is ``"hgb"`` (scikit-learn HistGradientBoosting, no extra dependency),
``"lightgbm"`` or ``"xgboost"`` (xgboost-cpu). All are scikit-learn estimators with a
fixed seed and single-process defaults suited to 2 cores. :class:`BoostingFamily` is the
``model.family: boosting`` of ``python -m gearml.train`` (:mod:`gearml.models.family`):
a detector, a grader and a pitted-area regressor, each logged as an MLflow sklearn model
whose signature names its feature columns. A calibrated detector
(:meth:`BoostingFamily.calibrate`) is logged as scikit-learn's ``CalibratedClassifierCV``
around it, so the logged model needs nothing beyond scikit-learn to load.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np
import pandas as pd
from sklearn.inspection import permutation_importance
from sklearn.utils.class_weight import compute_sample_weight

from gearml.common.checks import choice
from gearml.models.calibration import CalibrationChoice, calibrated_classifier, recording_weights, resolve_calibration
from gearml.models.evaluation import feature_columns
from gearml.models.family import Predictions, Split, pip_requirements
from gearml.plots.ml import importance_figure

__all__ = ["BOOSTING_KINDS", "BoostingConfig", "BoostingFamily", "make_classifier", "make_regressor"]

BOOSTING_KINDS = ("hgb", "lightgbm", "xgboost")


def make_classifier(kind: str, seed: int = 0, n_estimators: int = 300, learning_rate: float = 0.05,
                    max_depth: int | None = None, max_leaf_nodes: int = 31, n_jobs: int = 2):
    """Class imbalance is handled by the caller through ``sample_weight`` (the same for
    all three kinds; XGBoost has no ``class_weight``)."""
    choice("model", "kind", kind, BOOSTING_KINDS, f"choose one of {list(BOOSTING_KINDS)}")
    if kind == "hgb":
        from sklearn.ensemble import HistGradientBoostingClassifier
        return HistGradientBoostingClassifier(max_iter=n_estimators, learning_rate=learning_rate,
                                              max_depth=max_depth, max_leaf_nodes=max_leaf_nodes,
                                              random_state=seed,
                                              early_stopping=False)
    if kind == "lightgbm":
        from lightgbm import LGBMClassifier
        return LGBMClassifier(n_estimators=n_estimators, learning_rate=learning_rate,
                              max_depth=-1 if max_depth is None else max_depth,
                              num_leaves=max_leaf_nodes, random_state=seed, n_jobs=n_jobs, deterministic=True,
                              force_row_wise=True, verbose=-1)
    from xgboost import XGBClassifier
    return XGBClassifier(n_estimators=n_estimators, learning_rate=learning_rate,
                         max_depth=6 if max_depth is None else max_depth,
                         max_leaves=max_leaf_nodes, random_state=seed, n_jobs=n_jobs,
                         tree_method="hist")


def make_regressor(kind: str, seed: int = 0, n_estimators: int = 300, learning_rate: float = 0.05,
                   max_depth: int | None = None, max_leaf_nodes: int = 31, n_jobs: int = 2):
    choice("model", "kind", kind, BOOSTING_KINDS, f"choose one of {list(BOOSTING_KINDS)}")
    if kind == "hgb":
        from sklearn.ensemble import HistGradientBoostingRegressor
        return HistGradientBoostingRegressor(max_iter=n_estimators, learning_rate=learning_rate,
                                             max_depth=max_depth, max_leaf_nodes=max_leaf_nodes,
                                             random_state=seed, early_stopping=False)
    if kind == "lightgbm":
        from lightgbm import LGBMRegressor
        return LGBMRegressor(n_estimators=n_estimators, learning_rate=learning_rate,
                             max_depth=-1 if max_depth is None else max_depth,
                             num_leaves=max_leaf_nodes, random_state=seed, n_jobs=n_jobs,
                             deterministic=True, force_row_wise=True, verbose=-1)
    from xgboost import XGBRegressor
    return XGBRegressor(n_estimators=n_estimators, learning_rate=learning_rate,
                        max_depth=6 if max_depth is None else max_depth, max_leaves=max_leaf_nodes,
                        random_state=seed, n_jobs=n_jobs, tree_method="hist")


@dataclass(frozen=True)
class BoostingConfig:
    """The ``model`` config group of a boosting family (``conf/train/model/{hgb,lightgbm,xgboost}.yaml``)."""

    kind: str = "hgb"
    n_estimators: int = 300
    learning_rate: float = 0.05
    max_depth: int | None = None       # None: the kind's own default
    max_leaf_nodes: int = 31
    # feature columns used: those starting with one of these prefixes (None: every feature
    # column). A few self-calibrated statistics generalise to new units where a hundred
    # raw levels let a small training set be memorised.
    columns: tuple[str, ...] | None = None
    # the detector's own columns, the same prefix rule applied to ``columns``' set (None: the
    # detector uses ``columns`` too). Detection can rest on a few self-calibrated statistics
    # while grading needs the levels (README, *A learned matched-subspace detector*).
    detector_columns: tuple[str, ...] | None = None

    def __post_init__(self):
        choice("model", "kind", self.kind, BOOSTING_KINDS, f"choose one of {list(BOOSTING_KINDS)}")
        for key in ("columns", "detector_columns"):
            v = getattr(self, key)
            if v is not None and (not v or not all(isinstance(c, str) and c for c in v)):
                raise ValueError(f"model.{key} = {list(v)!r}: must be a non-empty list of column prefixes or null")

    def estimator_kw(self, seed: int, n_jobs: int) -> dict:
        return dict(seed=seed, n_estimators=self.n_estimators, learning_rate=self.learning_rate,
                    max_depth=self.max_depth, max_leaf_nodes=self.max_leaf_nodes, n_jobs=n_jobs)


# skops loads only the types it is told to trust: those of a fitted HistGradientBoosting,
# and of the calibration around a calibrated detector
_HGB_TRUSTED_TYPES = ["sklearn.ensemble._hist_gradient_boosting.predictor.TreePredictor",
                      "sklearn._loss.link.Interval", "sklearn._loss.link.LogitLink",
                      "sklearn._loss.link.MultinomialLogit", "sklearn._loss.loss.HalfBinomialLoss",
                      "sklearn._loss.loss.HalfMultinomialLoss",
                      "sklearn.calibration._CalibratedClassifier", "sklearn.calibration._SigmoidCalibration",
                      "sklearn.frozen._frozen.FrozenEstimator"]


class BoostingFamily:
    """Detector, grader and area regressor on the feature columns defined on training rows.

    Class imbalance: balanced sample weights for the two classifiers. The grader is fitted
    on graded windows only.
    """

    name: ClassVar[str] = "boosting"
    input_kind: ClassVar[str] = "features"

    #: where it trains and predicts: the CPU, whatever ``trainer.device`` (``auto`` gives cpu)
    device: ClassVar[str] = "cpu"

    def __init__(self, config: BoostingConfig, seed: int = 0, n_jobs: int = 2):
        self.config, self.seed, self.n_jobs = config, seed, n_jobs
        self.calibrated_, self.calibration_ = None, "none"

    @classmethod
    def from_config(cls, model: dict, seed: int, num_threads: int, device: str = "cpu") -> BoostingFamily:
        if device not in ("auto", "cpu"):
            raise ValueError(f"trainer.device = {device!r}: the boosting family trains on the CPU only "
                             "(trainer.device=cpu or auto)")
        md, cols, det = model.get("max_depth"), model.get("columns"), model.get("detector_columns")
        return cls(BoostingConfig(kind=str(model["kind"]), n_estimators=int(model["n_estimators"]),
                                  learning_rate=float(model["learning_rate"]),
                                  max_depth=None if md is None else int(md),
                                  max_leaf_nodes=int(model["max_leaf_nodes"]),
                                  columns=None if cols is None else tuple(str(c) for c in cols),
                                  detector_columns=None if det is None else tuple(str(c) for c in det)),
                   seed=int(seed), n_jobs=int(num_threads))

    def fit(self, train: Split, val: Split, n_grades: int, *, on_epoch=None, progress: bool = False):
        X, y = train.inputs, train.labels
        kind, kw = self.config.kind, self.config.estimator_kw(self.seed, self.n_jobs)
        # features undefined on every training window (e.g. a wheel TSA of windows shorter than
        # one wheel revolution) carry no information and break histogram binning
        prefixes = self.config.columns
        self.columns_ = [c for c in feature_columns(X) if X[c].notna().any()
                         and (prefixes is None or c.startswith(prefixes))]
        if not self.columns_:
            raise ValueError(f"model.columns = {list(prefixes)!r}: no feature column starts with any of them "
                             f"(columns: {feature_columns(X)[:8]} ...)")
        det = self.config.detector_columns
        self.detector_columns_ = self.columns_ if det is None else [c for c in self.columns_ if c.startswith(det)]
        if not self.detector_columns_:
            raise ValueError(f"model.detector_columns = {list(det)!r}: none of the model's columns starts with "
                             f"any of them (columns: {self.columns_[:8]} ...)")
        self.detector_ = make_classifier(kind, **kw).fit(
            X[self.detector_columns_], y.detect, sample_weight=compute_sample_weight("balanced", y.detect))
        X = X[self.columns_]
        gm = y.grade >= 0
        self.grader_ = make_classifier(kind, **kw).fit(
            X[gm], y.grade[gm], sample_weight=compute_sample_weight("balanced", y.grade[gm]))
        self.area_ = make_regressor(kind, **kw).fit(X, y.area)
        self.n_grades_ = n_grades
        self.calibrated_, self.calibration_ = None, "none"
        self.calibration_choice_ = CalibrationChoice("none", "none")
        return self

    def calibrate(self, val: Split, method: str) -> BoostingFamily:
        """Calibrate the detector's P(faulty) on ``val`` (:mod:`gearml.models.calibration`):
        ``predict`` and the logged detector then give the calibrated probability. The score
        calibrated is the detector's ``decision_function`` (log-odds) for hgb, its P(faulty)
        for lightgbm and xgboost (which have none). ``method`` none: the raw detector; auto:
        the map with the lowest out-of-fold Brier score on the validation units
        (:func:`~gearml.models.calibration.resolve_calibration`, kept in ``calibration_choice_``)."""
        X, w = val.inputs[self.detector_columns_], recording_weights(val.rows.recording_id)
        self.calibration_choice_ = resolve_calibration(method, self.detector_, X, val.labels.detect, val.rows, w)
        method = self.calibration_choice_.method
        self.calibrated_ = None if method == "none" else calibrated_classifier(
            self.detector_, X, val.labels.detect, method, sample_weight=w)
        self.calibration_ = method
        return self

    @property
    def detect_model_(self):
        """The detector as predicted and logged: the calibrated one once calibrated."""
        return self.detector_ if self.calibrated_ is None else self.calibrated_

    def predict(self, inputs: pd.DataFrame) -> Predictions:
        X = inputs[self.columns_]
        pg = np.zeros((len(inputs), self.n_grades_))
        # the grader knows only the grades it saw in training: place them among all grades
        pg[:, np.asarray(self.grader_.classes_, int)] = self.grader_.predict_proba(X)
        p = self.detect_model_.predict_proba(inputs[self.detector_columns_])[:, 1]
        return Predictions(p, pg, self.area_.predict(X))

    def importances(self, split: Split) -> pd.DataFrame | None:
        """Permutation importance of the detector on ``split`` (works for every kind)."""
        y = split.labels.detect
        if len(np.unique(y)) < 2:
            return None
        r = permutation_importance(self.detector_, split.inputs[self.detector_columns_], y, n_repeats=3,
                                   random_state=self.seed, scoring="balanced_accuracy")
        return pd.DataFrame({"feature": self.detector_columns_, "importance": r.importances_mean}
                            ).sort_values("importance", ascending=False)

    def log_diagnostics(self, val: Split, test: Split, test_pred: Predictions, grade_names) -> None:
        import mlflow   # lazy: about 2 s to import, and only a run logging needs it
        imp = self.importances(val)
        if imp is None:
            return
        mlflow.log_figure(importance_figure(imp.feature.tolist(), imp.importance.to_numpy(),
                                            "detector permutation importance (validation)",
                                            xlabel="decrease in balanced accuracy when permuted "
                                                   "(mean of 3 repeats)"),
                          "plots/feature_importance.png")
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "feature_importance.csv"
            imp.to_csv(path, index=False)
            mlflow.log_artifact(str(path), "tables")

    def log_models(self, test_inputs: pd.DataFrame, extra_files: dict[str, list[str]]) -> dict:
        detect, grade = (test_inputs[c].head(3) for c in (self.detector_columns_, self.columns_))
        return {"detect": self._log(self.detect_model_, "detector", detect, extra_files["detect"]),
                "grade": self._log(self.grader_, "grader", grade, extra_files["grade"])}

    def _log(self, est, name: str, example: pd.DataFrame, extra_files: list[str]):
        import mlflow   # lazy, as above
        from mlflow.models import infer_signature
        sig = infer_signature(example, est.predict_proba(example))
        if self.config.kind == "hgb":
            kw = {"skops_trusted_types": _HGB_TRUSTED_TYPES}
        else:
            kw = {"serialization_format": "cloudpickle"}  # skops cannot load LightGBM/XGBoost objects
        return mlflow.sklearn.log_model(est, name=name, signature=sig, input_example=example,
                                        pyfunc_predict_fn="predict_proba",
                                        pip_requirements=pip_requirements(self.config.kind),
                                        extra_files=extra_files, **kw)
