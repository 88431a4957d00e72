"""The ``data`` config group shared by train, evaluate and detectability: which generated
dataset, and how it is split (``conf/shared/data/*.yaml``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import pandas as pd

from gearml.datasets.splits import assign_splits, assign_unit_splits, limit_train_units

__all__ = ["DataConfig", "SplitConfig"]


@dataclass(frozen=True)
class SplitConfig:
    """How a dataset is split (:meth:`assign`).

    ``by="condition"`` (:func:`gearml.datasets.splits.assign_splits`): ``test_conditions``,
    ``(speed_rpm, torque_nm)`` cells that form the test split, never seen in training;
    ``val_replicates``: replicate indices (seeds) of the training cells used for validation
    (None: the last 25 %). ``by="unit"`` (:func:`gearml.datasets.splits.assign_unit_splits`,
    a units design): whole gearboxes, ``test_fraction`` and ``val_fraction`` of the units of
    each SNR, shuffled with ``seed``; ``train_units`` (learning curves) keeps that many of
    the training units, nested subsets (:func:`gearml.datasets.splits.limit_train_units`),
    the others in no split. ``calibration_fraction`` (``by="unit"`` only; 0: none) of the
    units of each SNR form the ``calibration`` split of conformal prediction, dealt after
    the test and val units so those stay the units of a run without it.
    """

    by: Literal["condition", "unit"] = "condition"
    test_conditions: tuple[tuple[float, float], ...] = ()
    val_replicates: tuple[int, ...] | None = None
    test_fraction: float = 0.25
    val_fraction: float = 0.25
    seed: int = 0
    train_units: int | None = None
    calibration_fraction: float = 0.0

    def __post_init__(self) -> None:
        if self.calibration_fraction and self.by != "unit":
            raise ValueError(f"data.split.calibration_fraction = {self.calibration_fraction!r}: only with "
                             "data.split.by = unit (it holds out whole gearboxes; a condition split "
                             "calibrates on its validation seeds)")
        if self.train_units is not None and self.by != "unit":
            raise ValueError(f"data.split.train_units = {self.train_units!r}: only with "
                             "data.split.by = unit (it keeps whole training gearboxes)")

    def assign(self, manifest: pd.DataFrame) -> pd.Series:
        """The split label (train / val / test, ``calibration`` with ``calibration_fraction``,
        or ``unused`` with ``train_units``) of every manifest row."""
        if self.by == "unit":
            split = assign_unit_splits(manifest, self.test_fraction, self.val_fraction, self.seed,
                                       calibration_fraction=self.calibration_fraction)
            if self.train_units is not None:
                split = limit_train_units(manifest, split, self.train_units, self.seed)
            return split
        return assign_splits(manifest, self.test_conditions, self.val_replicates)


@dataclass(frozen=True)
class DataConfig:
    """A dataset made by ``python -m gearml.generate`` (``dataset``: its folder) and its split."""

    dataset: str = ""
    split: SplitConfig = field(default_factory=SplitConfig)

    def path(self, cwd: str | Path = ".") -> Path:
        """The dataset folder, relative paths taken from ``cwd`` (where the command ran)."""
        p = Path(self.dataset)
        return p if p.is_absolute() else Path(cwd) / p
