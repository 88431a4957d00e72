"""Splits that cannot leak: by recording, with held-out operating conditions and seeds.

Windows of one recording always share its split. The test split holds whole operating
conditions (speed x torque cells) never seen in training; the validation split holds
the last replicate(s) (different seeds, hence different pit layouts, housing resonances
and noise) of the training conditions.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

__all__ = ["CALIBRATION", "SPLITS", "UNUSED", "assign_splits", "assign_unit_splits", "check_no_leak",
           "limit_train_units", "split_by_file"]

SPLITS = ("train", "val", "test")
#: the label of training units left out by :func:`limit_train_units` (in no split)
UNUSED = "unused"
#: the label of the conformal calibration units of :func:`assign_unit_splits`
#: (``calibration_fraction > 0``): never trained on, never early-stopped or tested on
CALIBRATION = "calibration"


def assign_splits(manifest: pd.DataFrame, test_conditions, val_replicates=None,
                  val_fraction: float = 0.25) -> pd.Series:
    """Split label per manifest row.

    Parameters
    ----------
    manifest : one row per recording with ``speed_rpm``, ``torque_nm`` and ``replicate``.
    test_conditions : list of ``[speed_rpm, torque_nm]`` cells that form the test split.
    val_replicates : replicate indices (seeds) of the training cells used for validation;
        default: the highest ``ceil(val_fraction * n_replicates)`` replicate indices.
    """
    for col in ("speed_rpm", "torque_nm", "replicate"):
        if col not in manifest.columns:
            raise ValueError(f"manifest has no column {col!r}: cannot split by condition")
    cells = {(float(s), float(t)) for s, t in test_conditions}
    present = set(zip(manifest.speed_rpm.astype(float), manifest.torque_nm.astype(float)))
    missing = cells - present
    if missing:
        raise ValueError(f"data.split.test_conditions = {sorted(missing)}: not in the dataset "
                         f"(conditions present: {sorted(present)})")
    is_test = np.array([(float(s), float(t)) in cells
                        for s, t in zip(manifest.speed_rpm, manifest.torque_nm)])
    reps = sorted(manifest.replicate.unique())
    if val_replicates is None:
        k = max(1, int(np.ceil(val_fraction * len(reps))))
        val_replicates = reps[-k:]
    val_replicates = set(int(r) for r in val_replicates)
    if not val_replicates < set(int(r) for r in reps):
        raise ValueError(f"data.split.val_replicates = {sorted(val_replicates)}: must be a proper "
                         f"subset of the replicates {[int(r) for r in reps]}")
    split = np.where(is_test, "test",
                     np.where(manifest.replicate.isin(val_replicates), "val", "train"))
    out = pd.Series(split, index=manifest.index, name="split")
    for name in SPLITS:
        if not (out == name).any():
            raise ValueError(f"split {name!r} is empty: adjust data.split.test_conditions or "
                             "val_replicates")
    return out


def assign_unit_splits(manifest: pd.DataFrame, test_fraction: float = 0.25, val_fraction: float = 0.25,
                       seed: int = 0, stratify: str | None = "snr_db",
                       calibration_fraction: float = 0.0) -> pd.Series:
    """Split label per manifest row of a units design: whole units per split.

    A unit is one gearbox over its life (``unit_id``): all its recordings, baseline included,
    share its split, so a model is scored on gearboxes it never saw. Units are shuffled with
    ``seed`` and dealt to test / val / train in the given fractions within each value of the
    ``stratify`` column (a unit's SNR: every split sees every noise level); each split gets at
    least one unit per stratum where the stratum has three or more.

    ``calibration_fraction > 0`` deals a further fraction of each stratum's units to
    :data:`CALIBRATION` (conformal prediction, :mod:`gearml.models.conformal`), after the
    test and val units in the same shuffled order: the test and validation units are
    exactly those of the same call without it, and only the training split shrinks.
    ``0`` (the default) gives the three splits of before, unchanged.
    """
    if "unit_id" not in manifest.columns:
        raise ValueError("manifest has no column 'unit_id': not a units design "
                         "(generate with design=units, or split by condition)")
    for name, v in (("test_fraction", test_fraction), ("val_fraction", val_fraction)):
        if not 0.0 < float(v) < 1.0:
            raise ValueError(f"data.split.{name} = {v!r}: must lie in (0, 1)")
    if not 0.0 <= float(calibration_fraction) < 1.0:
        raise ValueError(f"data.split.calibration_fraction = {calibration_fraction!r}: must lie in [0, 1)")
    if test_fraction + val_fraction + calibration_fraction >= 1.0:
        raise ValueError(f"data.split.test_fraction + val_fraction + calibration_fraction = "
                         f"{test_fraction + val_fraction + calibration_fraction!r}: must leave units for training")
    units = manifest.groupby("unit_id", sort=True).first()
    strata = units[stratify].fillna(-1.0) if stratify and stratify in units else pd.Series(0, index=units.index)
    rng = np.random.default_rng(seed)
    label: dict[str, str] = {}
    for _, ids in sorted(strata.groupby(strata).groups.items()):
        ids = list(ids)
        rng.shuffle(ids)
        n = len(ids)
        n_test = max(1, int(round(test_fraction * n))) if n >= 3 else 0
        n_val = max(1, int(round(val_fraction * n))) if n >= 3 else 0
        n_cal = max(1, int(round(calibration_fraction * n))) if n >= 4 and calibration_fraction > 0 else 0
        for i, u in enumerate(ids):
            label[u] = ("test" if i < n_test else "val" if i < n_test + n_val
                        else CALIBRATION if i < n_test + n_val + n_cal else "train")
    out = pd.Series(manifest.unit_id.map(label).to_numpy(), index=manifest.index, name="split")
    for name in SPLITS + ((CALIBRATION,) if calibration_fraction > 0 else ()):
        if not (out == name).any():
            raise ValueError(f"split {name!r} is empty: {units.shape[0]} units are too few for "
                             f"test_fraction {test_fraction}, val_fraction {val_fraction} and "
                             f"calibration_fraction {calibration_fraction}")
    return out


def limit_train_units(manifest: pd.DataFrame, split: pd.Series, n_units: int, seed: int = 0,
                      stratify: str | None = "snr_db") -> pd.Series:
    """Keep ``n_units`` of the training units and label the others :data:`UNUSED` (a learning
    curve: the same test and validation units, fewer training gearboxes).

    The training units are put in one seeded order that interleaves the ``stratify`` levels
    (a unit's SNR) round robin, each level shuffled, and the first ``n_units`` are kept: the
    subsets are nested (the 1k-recording set lies inside the 3k one) and every prefix sees
    the noise levels in proportion, so a learning curve measures data, not a shift of mix.
    """
    train = split == "train"
    units = manifest.loc[train].groupby("unit_id", sort=True).first()
    n = int(n_units)
    if not 1 <= n <= len(units):
        raise ValueError(f"data.split.train_units = {n_units!r}: must lie in 1..{len(units)} "
                         "(the training units of this split)")
    strata = units[stratify].fillna(-1.0) if stratify and stratify in units else pd.Series(0, index=units.index)
    rng = np.random.default_rng([int(seed), 1])
    queues = []
    for _, ids in sorted(strata.groupby(strata).groups.items()):
        ids = list(ids)
        rng.shuffle(ids)
        queues.append(ids)
    order = [q[i] for i in range(max(map(len, queues))) for q in queues if i < len(q)]
    keep = set(order[:n])
    out = split.copy()
    out[train & ~manifest.unit_id.isin(keep)] = UNUSED
    return out


def split_by_file(files: pd.Series, test_files, val_files=()) -> pd.Series:
    """Split by recording file (real data): every window of a file shares its split."""
    test_files, val_files = set(test_files), set(val_files)
    return pd.Series(np.where(files.isin(test_files), "test",
                              np.where(files.isin(val_files), "val", "train")),
                     index=files.index, name="split")


def check_no_leak(groups: pd.Series, split: pd.Series) -> None:
    """Raise if any group (recording id, file, unit) appears in more than one split."""
    per_group = pd.DataFrame({"g": groups.values, "s": split.values}).groupby("g").s.nunique()
    leaked = per_group[per_group > 1]
    if len(leaked):
        raise ValueError(f"{len(leaked)} recordings appear in more than one split, "
                         f"e.g. {list(leaked.index[:3])}")
