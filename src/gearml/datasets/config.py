"""The ``data`` config group shared by train, evaluate and detectability: which generated
dataset, and how it is split (``conf/shared/data/*.yaml``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["DataConfig", "SplitConfig"]


@dataclass(frozen=True)
class SplitConfig:
    """How :func:`gearml.datasets.splits.assign_splits` splits a dataset.

    ``test_conditions``: ``(speed_rpm, torque_nm)`` cells that form the test split, never seen
    in training; ``val_replicates``: replicate indices (seeds) of the training cells used for
    validation (None: the last 25 %).
    """

    test_conditions: tuple[tuple[float, float], ...] = ()
    val_replicates: tuple[int, ...] | None = None


@dataclass(frozen=True)
class DataConfig:
    """A dataset made by ``python -m gearml.generate`` (``dataset``: its folder) and its split."""

    dataset: str = ""
    split: SplitConfig = field(default_factory=SplitConfig)

    def path(self, cwd: str | Path = ".") -> Path:
        """The dataset folder, relative paths taken from ``cwd`` (where the command ran)."""
        p = Path(self.dataset)
        return p if p.is_absolute() else Path(cwd) / p
