"""Inputs of the rig experiments: the real SpectraQuest files and a generated rig-matched
dataset as order-domain windows (and images), and the two tabular model families.

Shared by :mod:`gearml.validation.rig` and :mod:`gearml.validation.indicators`, as are the
typed ``data:``, ``features:`` and ``image:`` blocks of ``conf/rig/config.yaml``
(:class:`RigDataConfig`, :class:`RigFeaturesConfig`, :class:`RigImageConfig`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from gearml.datasets.store import open_dataset
from gearml.features.order_domain import estimate_samples_per_rev, order_window_features
from gearml.features.order_images import order_spectrogram_images
from gearml.io.readers import RecordingReadError
from gearml.io.spectraquest import read_spectraquest

__all__ = ["RigConfigError", "RigDataConfig", "RigFeaturesConfig", "RigImageConfig", "make_model",
           "real_recordings", "real_windows", "sim_recordings", "sim_windows"]


class RigConfigError(ValueError):
    pass


@dataclass(frozen=True)
class RigDataConfig:
    """The ``data:`` block of ``conf/rig/config.yaml``: the real recordings and the simulated
    dataset (relative paths are taken from the directory the command ran in)."""

    real_folder: str = "../shared/data/spectraquest-gfd"   # SpectraQuest CSV files, read in place
    channel: str = "a1"                # accelerometer of the windowed experiments and of the speed estimate
    spr_range: tuple[float, float] = (400.0, 470.0)   # samples per input revolution searched for the 32x line
    sim_dataset: str = "data/datasets/rig_sim"        # made by python -m gearml.generate experiment=rig_sim

    def real_path(self, cwd: str | Path = ".") -> Path:
        """The real recordings' folder, a relative one taken from ``cwd``."""
        p = Path(self.real_folder)
        return p if p.is_absolute() else Path(cwd) / p

    def sim_path(self, cwd: str | Path = ".") -> Path:
        """The simulated dataset's folder, a relative one taken from ``cwd``."""
        p = Path(self.sim_dataset)
        return p if p.is_absolute() else Path(cwd) / p


@dataclass(frozen=True)
class RigFeaturesConfig:
    """The ``features:`` block of ``conf/rig/config.yaml``: the order-domain windows
    (:func:`gearml.features.order_domain.order_window_features`)."""

    revs_per_window: int = 16          # input-shaft revolutions per window
    max_order: int = 120               # highest order of the order-spectrum features


@dataclass(frozen=True)
class RigImageConfig:
    """The ``image:`` block of ``conf/rig/config.yaml``: the CNN's order spectrogram per window
    (:func:`gearml.features.order_images.order_spectrogram_images`)."""

    seg_revs: float = 0.5              # revolutions per segment (resolution 1 / seg_revs orders)
    hop_revs: float = 0.25             # revolutions between segments
    max_order: float = 120.0           # highest order of the image (inclusive)


def _windows_of(x, spr: float, meta: dict, rows: list, images: list | None, image_kw, kw) -> None:
    feats = order_window_features(x, spr, 32, **kw)
    rows.extend({**meta, "samples_per_rev": spr, **r} for r in feats)
    if images is not None:
        img = order_spectrogram_images(x, spr, revs_per_window=kw.get("revs_per_window", 16),
                                       **(image_kw or {}))
        if len(img) != len(feats):
            raise RuntimeError(f"internal: {len(img)} images for {len(feats)} feature windows")
        images.append(img)


def _result(rows: list, images: list | None):
    df = pd.DataFrame(rows)
    return df if images is None else (df, np.concatenate(images))


def real_recordings(folder, channels) -> list:
    """The SpectraQuest files in ``folder`` with ``channels``, through
    :func:`gearml.io.spectraquest.read_spectraquest` (every file validated; a bad one or a
    missing folder is a :class:`RigConfigError` naming it). The absolute rate the reader
    assumes is never used here: everything downstream is per revolution."""
    try:
        return read_spectraquest(folder, channels=list(channels))
    except RecordingReadError as exc:
        raise RigConfigError(f"data.real_folder = {str(folder)!r}: {exc}") from None


def real_windows(folder, channel: str = "a1", spr_range=(400.0, 470.0), with_images: bool = False,
                 image_kw: dict | None = None, **kw):
    """Order-domain feature rows of every ``{h|b}30hz{load}.csv.gz`` in ``folder``;
    with ``with_images`` also their order spectrogram images, ``(rows, images)``."""
    rows: list = []
    images: list | None = [] if with_images else None
    for rec in real_recordings(folder, [channel]):
        x = rec.channels[channel]
        spr = estimate_samples_per_rev(x, 32, spr_range)
        meta = {"recording": rec.path.name, "label": int(rec.metadata["label"] != "healthy"),
                "load_percent": int(rec.metadata["load_percent"]), "source": "real"}
        _windows_of(x, spr, meta, rows, images, image_kw, kw)
    return _result(rows, images)


def sim_recordings(dataset_path):
    """``(manifest row, acceleration, samples per revolution)`` for each recording of a
    generated dataset. Samples per revolution come from the recording's ``speed_rpm``
    channel (mean over the recording) and its sampling rate: the simulated 32x line is too
    weak for the mesh-line estimate used on the real files (see the module docstring)."""
    ds = open_dataset(dataset_path)
    fs_hz = float(ds.card["fs_hz"])
    speed_ch = list(ds.card["channels"]).index("speed_rpm")
    for rows_m, arr in ds.iter_shards():
        for (_, m), sig in zip(rows_m.iterrows(), arr):
            yield m, np.asarray(sig[0], dtype=float), fs_hz * 60.0 / float(np.mean(sig[speed_ch], dtype=float))


def sim_windows(dataset_path, with_images: bool = False, image_kw: dict | None = None, **kw):
    """The same rows for a generated dataset (:func:`sim_recordings`; label = not healthy)."""
    rows: list = []
    images: list | None = [] if with_images else None
    for m, x, spr in sim_recordings(dataset_path):
        meta = {"recording": m.recording_id, "label": int(m.fault_type != "healthy"),
                "load_percent": float(m.torque_nm), "source": "sim"}
        _windows_of(x, spr, meta, rows, images, image_kw, kw)
    return _result(rows, images)


def make_model(name: str, seed: int):
    if name == "hgb":
        from sklearn.ensemble import HistGradientBoostingClassifier
        return HistGradientBoostingClassifier(max_iter=200, learning_rate=0.05, random_state=seed,
                                              class_weight="balanced")
    if name == "logreg":
        from sklearn.linear_model import LogisticRegression
        from sklearn.pipeline import make_pipeline
        from sklearn.preprocessing import StandardScaler
        return make_pipeline(StandardScaler(), LogisticRegression(C=0.1, max_iter=2000,
                                                                  class_weight="balanced"))
    raise RigConfigError(f"models entry {name!r}: choose hgb, logreg or cnn")
