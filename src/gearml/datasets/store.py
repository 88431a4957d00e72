"""Generated dataset on disk: layout, content hash, and a reader.

Layout of a dataset folder::

    design.json          resolved config + config hash, written first (identifies the run)
    shards/shard-000000.npy   float32 (n_recordings_in_shard, n_channels, n_samples)
    manifest.parquet     one row per recording: labels + shard file + row in shard
    dataset.json         dataset card: config, versions, git commit, class counts, hash
    overview.png         class balance, design coverage, one spectrum per grade

Every file is written to a temporary name in the same folder and renamed into place
(:mod:`gearml.common.atomic`),
so a reader (or a resumed run) never sees a partial file. A dataset is complete when
``dataset.json`` exists.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

__all__ = ["CHANNELS", "Dataset", "content_hash", "open_dataset", "open_units_dataset", "require_units_design",
           "shard_name"]

CHANNELS = ("acceleration_m_s2", "tach_v", "speed_rpm")


def shard_name(i: int) -> str:
    return f"shards/shard-{i:06d}.npy"


def content_hash(root: Path, specs: list[dict], n_shards: int) -> str:
    """sha256 over the canonical JSON of the specs and the bytes of every shard, in order.

    Independent of file timestamps, Parquet writer versions and the executor.
    """
    h = hashlib.sha256()
    h.update(json.dumps(specs, sort_keys=True, separators=(",", ":")).encode())
    for i in range(n_shards):
        with open(root / shard_name(i), "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
    return h.hexdigest()


@dataclass
class Dataset:
    """A generated dataset opened for reading; signals are memory-mapped, not loaded."""

    root: Path
    manifest: pd.DataFrame
    card: dict

    @property
    def channels(self) -> tuple[str, ...]:
        return tuple(self.card.get("channels", CHANNELS))

    @property
    def fs_hz(self) -> float:
        return float(self.manifest["fs_hz"].iloc[0])

    def __len__(self) -> int:
        return len(self.manifest)

    def _shard(self, name: str) -> np.ndarray:
        return np.load(self.root / name, mmap_mode="r")

    def signals(self, i: int) -> np.ndarray:
        """(n_channels, n_samples) float32 view of recording ``i`` (manifest row order)."""
        row = self.manifest.iloc[i]
        return self._shard(row["shard"])[int(row["shard_row"])]

    def channel(self, i: int, name: str = "acceleration_m_s2") -> np.ndarray:
        return self.signals(i)[self.channels.index(name)]

    def iter_shards(self):
        """Yield (manifest rows, float32 array) one shard at a time (bounded memory)."""
        for name, rows in self.manifest.groupby("shard", sort=True):
            yield rows.sort_values("shard_row"), self._shard(name)


def open_dataset(path) -> Dataset:
    """Open a complete dataset folder written by ``python -m gearml.generate``."""
    root = Path(path)
    card_path = root / "dataset.json"
    if not card_path.is_file():
        state = "does not exist" if not root.exists() else "is incomplete (no dataset.json)"
        raise FileNotFoundError(f"dataset {root}: {state}; run python -m gearml.generate")
    card = json.loads(card_path.read_text())
    manifest = pd.read_parquet(root / "manifest.parquet")
    return Dataset(root, manifest, card)


def require_units_design(dataset: Dataset, what: str) -> pd.DataFrame:
    """``dataset``'s manifest, or ValueError naming the dataset and the missing column when it
    is not a units design (``unit_id`` and ``baseline``): ``what`` needs one."""
    man = dataset.manifest
    for col in ("unit_id", "baseline"):
        if col not in man.columns:
            raise ValueError(f"dataset {dataset.root}: manifest has no column {col!r}: {what} "
                             "need a units design (generate design=units)")
    return man


def open_units_dataset(path, what: str = "gearboxes over their life") -> Dataset:
    """:func:`open_dataset`, for a units design only (:func:`require_units_design`)."""
    ds = open_dataset(path)
    require_units_design(ds, what)
    return ds
