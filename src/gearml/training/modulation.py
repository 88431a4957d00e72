"""Fitting the learned modulation subspace of ``features.modulation`` on the training units.

The subspace (:class:`gearml.features.modulation.ModulationSubspace`) is a learned part of
the model: it is fitted on the training split only (never a validation, calibration or
test unit), on the pitted recordings whose tooth signature stands well above the noise --
at least :data:`FIT_MIN_SNR_DB` and grade :data:`FIT_MIN_GRADE` (moderate) or worse -- at
most :data:`FIT_MAX_RECORDINGS` of them, drawn with the run's seed. Measured on the
``fleet`` design (1,000 of them): the two leading directions hold 0.553 + 0.209 of the
unit-norm coefficient vectors' variance; the statistic alone then reaches held-out AUROC
0.472 / 0.769 / 0.902 / 0.974 at 0 / 10 / 20 / 30 dB
(``benchmarks/localization_accuracy.py --experiment fleet --detection``). :data:`DIMS` = 2:
a third direction (0.14 more of the variance) did not raise the held-out AUROC in a
comparison on 100 training / 120 test units (session 8).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from gearml.features.modulation import N_BUMPS, ModulationSubspace

__all__ = ["DIMS", "FIT_MAX_RECORDINGS", "FIT_MIN_GRADE", "FIT_MIN_SNR_DB", "fit_recordings", "fit_subspace"]

FIT_MIN_SNR_DB = 20.0
FIT_MIN_GRADE = 2
FIT_MAX_RECORDINGS = 1000
DIMS = 2


def fit_recordings(manifest: pd.DataFrame, split_of: dict, seed: int,
                   max_recordings: int = FIT_MAX_RECORDINGS) -> list[str]:
    """The recording ids the subspace is fitted on: monitored pitted recordings of training
    units (``split_of[recording_id] == 'train'``) at >= :data:`FIT_MIN_SNR_DB` (a noise-free
    recording counts) and grade >= :data:`FIT_MIN_GRADE`, at most ``max_recordings`` drawn
    with ``seed`` (sorted)."""
    m = manifest
    snr = pd.to_numeric(m.snr_db, errors="coerce").fillna(np.inf)
    pick = ((m.recording_id.map(split_of) == "train").to_numpy() & ~m.baseline.astype(bool).to_numpy()
            & (m.fault_type == "pitting").to_numpy() & (m.grade >= FIT_MIN_GRADE).to_numpy()
            & (snr >= FIT_MIN_SNR_DB).to_numpy())
    ids = sorted(m.recording_id[pick])
    if len(ids) > max_recordings:
        rng = np.random.default_rng(seed)
        ids = sorted(rng.choice(ids, size=max_recordings, replace=False).tolist())
    return ids


def fit_subspace(coefficients: pd.DataFrame, dims: int = DIMS) -> ModulationSubspace:
    """The subspace of the ``c0`` .. ``c15`` columns of
    :func:`gearml.datasets.feature_cache.modulation_coefficient_table` (rows without
    coefficients, a recording without a usable baseline, are left out). ValueError when
    fewer than ``dims`` rows have coefficients."""
    cols = [f"c{i}" for i in range(2 * N_BUMPS)]
    if not set(cols) <= set(coefficients.columns):
        raise ValueError("features.modulation: no training recording has modulation coefficients (no "
                         f"pitted recording of a training unit at >= {FIT_MIN_SNR_DB:g} dB and grade >= "
                         f"{FIT_MIN_GRADE} with a baseline at its operating point)")
    c = coefficients[cols].dropna().to_numpy(float)
    if c.shape[0] < dims:
        raise ValueError(f"features.modulation: {c.shape[0]} training recordings have modulation "
                         f"coefficients; the subspace needs at least {dims}")
    return ModulationSubspace.fit(c, dims)
