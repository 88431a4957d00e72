"""Trivial baselines shown beside every model (scikit-learn estimator contract)."""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils.validation import check_is_fitted

__all__ = ["MajorityClassifier", "ThresholdDetector"]


class MajorityClassifier(ClassifierMixin, BaseEstimator):
    """Always predicts the most frequent training class (probabilities = class priors)."""

    def fit(self, X, y):
        y = np.asarray(y)
        self.classes_, counts = np.unique(y, return_counts=True)
        self.prior_ = counts / counts.sum()
        return self

    def predict_proba(self, X):
        check_is_fitted(self)
        return np.tile(self.prior_, (len(X), 1))

    def predict(self, X):
        check_is_fitted(self)
        return np.full(len(X), self.classes_[int(np.argmax(self.prior_))])


class ThresholdDetector(ClassifierMixin, BaseEstimator):
    """One-feature threshold detector, e.g. on RMS or kurtosis (binary labels 0/1).

    ``fit`` picks the feature among ``features`` (column names of a DataFrame ``X``) and
    the threshold and direction that maximise balanced accuracy on the training data.
    ``predict_proba`` is a logistic squash of the signed distance to the threshold, in
    units of the feature's training standard deviation (monotone, so AUROC is that of
    the raw feature).
    """

    def __init__(self, features=("rms", "kurtosis")):
        self.features = features

    def fit(self, X, y):
        y = np.asarray(y).astype(int)
        best = (-1.0, None, None, None)
        for name in self.features:
            v = np.asarray(X[name], dtype=float)
            cand = np.unique(np.quantile(v, np.linspace(0.01, 0.99, 99)))
            for sign in (1.0, -1.0):
                for t in cand:
                    pred = (sign * (v - t) > 0).astype(int)
                    tpr = np.mean(pred[y == 1] == 1) if np.any(y == 1) else 0.0
                    tnr = np.mean(pred[y == 0] == 0) if np.any(y == 0) else 0.0
                    bal = 0.5 * (tpr + tnr)
                    if bal > best[0]:
                        best = (bal, name, float(t), sign)
        self.train_balanced_accuracy_, self.feature_, self.threshold_, self.sign_ = best
        self.scale_ = float(np.std(np.asarray(X[self.feature_], dtype=float))) or 1.0
        self.classes_ = np.array([0, 1])
        return self

    def decision_function(self, X):
        check_is_fitted(self)
        v = np.asarray(X[self.feature_], dtype=float)
        return self.sign_ * (v - self.threshold_) / self.scale_

    def predict_proba(self, X):
        p1 = 1.0 / (1.0 + np.exp(-4.0 * self.decision_function(X)))
        return np.column_stack([1 - p1, p1])

    def predict(self, X):
        return (self.decision_function(X) > 0).astype(int)
