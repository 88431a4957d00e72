"""The model-family interface: what ``python -m gearml.train`` asks of a family.

A family (``model.family`` in ``conf/train/model/*.yaml``) turns the windows of a dataset into
the three task outputs -- P(faulty), grade probabilities, pitted-area fraction -- and
logs its task models (``detector``, ``grader``) to MLflow with a signature. Families:
:class:`gearml.models.boosting.BoostingFamily` (one gradient-boosting estimator per task
on the scalar feature table) and :class:`gearml.models.cnn.CNNFamily` (one multi-task
CNN on spectrogram images); the registry is :data:`gearml.models.families.FAMILIES`.

Loading is family-independent: :func:`gearml.tracking.loading.load_model` reads the
MLflow model and its :class:`~gearml.models.card.ModelCard`, and the logged signature
says what the model takes -- named feature columns or an image tensor
(:data:`INPUT_KINDS`) -- so predict and evaluate build its inputs without knowing the
family. A new family is one module implementing :class:`ModelFamily`, one line in the
registry and one ``conf/train/model/<name>.yaml``.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import metadata
from typing import Any, Callable, ClassVar, Protocol

import numpy as np
import pandas as pd

__all__ = ["INPUT_KINDS", "ModelFamily", "Predictions", "Split", "TaskLabels", "pip_requirements"]

#: What a family's models take: rows of the scalar feature table
#: (:func:`gearml.datasets.feature_cache.feature_table`), or spectrogram images
#: (:func:`gearml.datasets.feature_cache.image_cache`).
INPUT_KINDS = ("features", "images")


@dataclass(frozen=True)
class TaskLabels:
    """Per-window targets of the three tasks."""

    detect: np.ndarray   # 1 = faulty, 0 = healthy
    grade: np.ndarray    # index into the run's grades; -1 = no grade (not scored)
    area: np.ndarray     # pitted-area fraction


@dataclass(frozen=True)
class Predictions:
    """What every family predicts for ``n`` windows."""

    p_faulty: np.ndarray      # (n,) P(faulty)
    grade_proba: np.ndarray   # (n, n_grades) grade probabilities, in the order of the grades
    area: np.ndarray          # (n,) pitted-area fraction


@dataclass(frozen=True)
class Split:
    """The windows of one split: their label rows, the family's inputs for them (a feature
    DataFrame, or images indexable by row), and their targets -- all in the same order."""

    rows: pd.DataFrame
    inputs: Any
    labels: TaskLabels


class ModelFamily(Protocol):
    """A model family, scikit-learn style: configured at construction, fitted by
    :meth:`fit` (attributes ending in ``_`` hold the fitted state), then asked to predict
    and log."""

    name: ClassVar[str]          # the model.family value that selects it
    input_kind: ClassVar[str]    # one of INPUT_KINDS
    device: str                  # the torch device it trains on ("cpu" for a CPU-only family)
    #: after :meth:`fit` / :meth:`calibrate`: the calibration map the detector carries
    #: (:class:`gearml.models.calibration.CalibrationChoice`; ``auto`` resolved)
    calibration_choice_: Any

    @classmethod
    def from_config(cls, model: dict, seed: int, num_threads: int, device: str = "cpu") -> ModelFamily:
        """The family configured from the ``model`` config group (validated here, once);
        ``device`` is the ``trainer.device`` setting (auto, cpu, cuda): a family that cannot
        honour it raises a ValueError naming it."""
        ...

    def fit(self, train: Split, val: Split, n_grades: int, *,
            on_epoch: Callable[[int, dict], None] | None = None, progress: bool = False) -> ModelFamily:
        """Fit on ``train``; ``val`` is for early stopping only (model selection).
        ``on_epoch(epoch, metrics)`` receives per-epoch metrics where a family has epochs."""
        ...

    def calibrate(self, val: Split, method: str) -> ModelFamily:
        """Fit the ``method`` calibration of P(faulty) (``model.calibration``, one of
        :data:`gearml.models.card.CALIBRATIONS`, or ``auto``: the one with the lowest
        out-of-fold Brier score on the validation units, :func:`gearml.models.calibration.resolve_calibration`)
        on ``val`` -- the validation split, never the test one -- and keep the choice in
        ``calibration_choice_``. From then on ``predict`` and the logged detector return the
        calibrated probability; ``none`` restores the raw one."""
        ...

    def predict(self, inputs) -> Predictions:
        ...

    def log_diagnostics(self, val: Split, test: Split, test_pred: Predictions, grade_names) -> None:
        """Family-specific plots/tables (importances, learning curves, ...) into the active run."""
        ...

    def log_models(self, test_inputs, extra_files: dict[str, list[str]]) -> dict[str, Any]:
        """Log the ``detector`` and ``grader`` MLflow models (signature and input example
        from ``test_inputs``; ``extra_files[task]`` beside each) into the active run;
        returns MLflow's model info per task (``detect``, ``grade``)."""
        ...


# the packages a logged model of each kind needs beyond the common stack
_EXTRA_PACKAGES = {"lightgbm": ["lightgbm"], "xgboost": ["xgboost-cpu"], "cnn": ["torch"]}


def pip_requirements(kind: str) -> list[str]:
    """Pinned requirements (installed versions) of a logged model of ``kind``."""
    pkgs = ["numpy", "pandas", "scikit-learn", "scipy"] + _EXTRA_PACKAGES.get(kind, [])
    out = []
    for p in pkgs:
        try:
            out.append(f"{p}=={metadata.version(p)}")
        except metadata.PackageNotFoundError:
            out.append(p)
    return out
